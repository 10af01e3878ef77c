"""Reference data sets (CSV with provenance columns, docs/reference-data.md): the shipped ones and a user's own, validated on load."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

REFERENCE_DIR = Path(__file__).parent / "reference"

PROVENANCE = ("source", "figure_or_table", "digitised_how")
LATERAL = ("r_over_R", "y_over_w")
CONDITION_NAMES = ("reynolds_number", "size_ratio", "distance_ratio", "aspect_ratio", "concentration")
CONDITIONS = tuple(f"{name}{suffix}" for name in CONDITION_NAMES for suffix in ("", "_min", "_max"))
KINDS = {
    "equilibrium": {"lateral": True, "one_of": (), "required": ()},
    "distribution": {"lateral": True, "one_of": ("L", "t_star"), "required": ("density", "normalisation")},
    "trajectory": {"lateral": True, "one_of": ("t_star", "travel_over_R", "travel_over_w"), "required": ()},
    "lift_profile": {"lateral": True, "one_of": (), "required": ("lift",)},
    "inner_annulus_onset": {"lateral": False, "one_of": (), "required": ("reynolds_number",)},
}
NORMALISATIONS = ("area_density", "relative_to_initial")
NUMERIC = LATERAL + CONDITIONS + ("L", "t_star", "travel_over_R", "travel_over_w", "density", "lift", "low", "high")
TEXT = ("kind", "label", "note", "normalisation") + PROVENANCE


@dataclass(frozen=True)
class Reference:
    """One reference data set: its name (file stem), file, kind, lateral column and rows."""

    name: str
    path: Path
    kind: str
    lateral: str | None
    table: pd.DataFrame

    def sources(self) -> list[str]:
        """The distinct sources cited by its rows."""
        return sorted(set(self.table["source"]))


def shipped_references() -> list[str]:
    """Names of the reference data sets shipped with pinch (analysis/reference/*.csv)."""
    return sorted(p.stem for p in REFERENCE_DIR.glob("*.csv"))


def resolve(name_or_path) -> Path:
    """A shipped data set's file by name, or the given CSV file."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".csv" and candidate.is_file():
        return candidate
    shipped = REFERENCE_DIR / f"{name_or_path}.csv"
    if shipped.is_file():
        return shipped
    raise FileNotFoundError(f"reference {name_or_path!r} is neither a CSV file nor a shipped data set "
                            f"(shipped: {shipped_references()})")


def _fail(path: Path, message: str) -> None:
    raise ValueError(f"{path}: {message} (schema: docs/reference-data.md)")


def load_reference(name_or_path) -> Reference:
    """Read and validate one reference CSV ('#' lines are comments); errors name the file, row and column."""
    path = resolve(name_or_path)
    table = pd.read_csv(path, comment="#", dtype=str, keep_default_na=False, skipinitialspace=True)
    if table.empty:
        _fail(path, "has no rows")
    unknown = [c for c in table.columns if c not in NUMERIC + TEXT]
    if unknown:
        _fail(path, f"unknown columns {unknown}; known: {sorted(NUMERIC + TEXT)}")
    for column in ("kind", "label") + PROVENANCE:
        if column not in table.columns:
            _fail(path, f"column {column!r} is required")
        empty = table.index[table[column].str.strip() == ""]
        if len(empty):
            _fail(path, f"data row {empty[0] + 1}: column {column!r} must not be empty")
    kinds = set(table["kind"])
    if len(kinds) != 1 or next(iter(kinds)) not in KINDS:
        _fail(path, f"column 'kind' must hold one of {sorted(KINDS)}, the same on every row; found {sorted(kinds)}")
    kind = next(iter(kinds))
    rules = KINDS[kind]
    lateral = [c for c in LATERAL if c in table.columns]
    if rules["lateral"] and len(lateral) != 1:
        _fail(path, f"a {kind} data set needs exactly one of the columns {list(LATERAL)}, found {lateral}")
    for column in rules["required"]:
        if column not in table.columns:
            _fail(path, f"a {kind} data set needs the column {column!r}")
    if rules["one_of"] and sum(c in table.columns for c in rules["one_of"]) != 1:
        _fail(path, f"a {kind} data set needs exactly one of the columns {list(rules['one_of'])}")
    numeric = table.copy()
    for column in [c for c in table.columns if c in NUMERIC]:
        values = pd.to_numeric(table[column].replace("", np.nan), errors="coerce")
        bad = table.index[values.isna() & (table[column].str.strip() != "")]
        if len(bad):
            _fail(path, f"data row {bad[0] + 1}: column {column!r} must be a number, got {table[column][bad[0]]!r}")
        numeric[column] = values.astype(float)
    required_numbers = lateral[:1] if rules["lateral"] else []
    required_numbers += [c for c in rules["required"] + rules["one_of"] if c in NUMERIC and c in table.columns]
    for column in required_numbers:
        if numeric[column].isna().any():
            row = int(numeric.index[numeric[column].isna()][0]) + 1
            _fail(path, f"data row {row}: column {column!r} must not be empty in a {kind} data set")
    if kind == "distribution":
        wrong = sorted(set(table["normalisation"]) - set(NORMALISATIONS))
        if wrong:
            _fail(path, f"column 'normalisation' must be one of {list(NORMALISATIONS)}, found {wrong}")
    return Reference(name=path.stem, path=path, kind=kind, lateral=lateral[0] if lateral else None, table=numeric)


def load_references(names) -> list[Reference]:
    """``load_reference`` of each name or path, in order, without duplicates."""
    seen, loaded = set(), []
    for name in names:
        reference = load_reference(name)
        if reference.path.resolve() not in seen:
            seen.add(reference.path.resolve())
            loaded.append(reference)
    return loaded


def lift_zero_crossing(reference: Reference) -> float:
    """r/R where a lift profile changes sign from outward to inward (linear interpolation): its stable position."""
    if reference.kind != "lift_profile":
        raise ValueError(f"{reference.path}: lift_zero_crossing needs a lift_profile data set, not {reference.kind}")
    table = reference.table.sort_values(reference.lateral)
    x, lift = table[reference.lateral].to_numpy(), table["lift"].to_numpy()
    change = np.flatnonzero((lift[:-1] > 0) & (lift[1:] <= 0))
    if not len(change):
        raise ValueError(f"{reference.path}: the lift never changes sign from > 0 to <= 0")
    i = change[0]
    return float(x[i] + lift[i] * (x[i + 1] - x[i]) / (lift[i] - lift[i + 1]))
