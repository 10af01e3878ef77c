"""The campaign's ``[analysis]`` table (manifest.json "analysis", docs/data-format.md) read into validated settings with defaults."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

FIGURES = ("trajectories", "distributions", "stable_position", "velocity_profile", "lift_profile")
PAPER_SECTIONS = (0.0, 0.08, 0.16, 0.32, 0.69)
"""The paper's Fig. 6 sections (L), the default for pipe campaigns."""


@dataclass(frozen=True)
class AnalysisSettings:
    """What to compute; ``None`` sections/times/parameter/figures mean "choose from the data"."""

    sections: tuple[float, ...] | None = None
    times: tuple[float, ...] | None = None
    bins: int = 20
    confidence: float = 0.95
    bootstrap_method: str = "bca"
    resamples: int = 2000
    reference: tuple[str, ...] = ()
    figures: tuple[str, ...] | None = None
    parameter: str | None = None
    equilibrium_window: float = 0.25
    lift_window: float = 0.5

    def to_dict(self) -> dict:
        return asdict(self)


def _fail(key: str, rule: str, value) -> None:
    raise ValueError(f"manifest.json analysis.{key}: {rule}, got {value!r}")


def _numbers(key: str, value, *, minimum: float = 0.0) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                       for v in value):
        _fail(key, "must be a list of numbers", value)
    if not all(math.isfinite(v) and v >= minimum for v in value):
        _fail(key, f"every value must be finite and >= {minimum:g}", value)
    return tuple(float(v) for v in value)


def settings_from_table(table: dict | None) -> AnalysisSettings:
    """Validated settings from a parsed ``[analysis]`` table; absent keys take the defaults."""
    table = dict(table or {})
    known = set(AnalysisSettings.__dataclass_fields__)
    unknown = sorted(set(table) - known)
    if unknown:
        _fail(unknown[0], f"unknown key (known: {sorted(known)})", table[unknown[0]])
    values: dict = {}
    for key in ("sections", "times"):
        if key in table:
            values[key] = _numbers(key, table[key])
    if "bins" in table:
        if not isinstance(table["bins"], int) or isinstance(table["bins"], bool) or table["bins"] < 2:
            _fail("bins", "must be an integer >= 2", table["bins"])
        values["bins"] = table["bins"]
    if "confidence" in table:
        if not isinstance(table["confidence"], (int, float)) or not 0 < table["confidence"] < 1:
            _fail("confidence", "must lie in (0, 1)", table["confidence"])
        values["confidence"] = float(table["confidence"])
    if "bootstrap_method" in table:
        method = str(table["bootstrap_method"]).lower()
        if method not in ("bca", "percentile"):
            _fail("bootstrap_method", "must be 'bca' or 'percentile'", table["bootstrap_method"])
        values["bootstrap_method"] = method
    if "resamples" in table:
        if not isinstance(table["resamples"], int) or isinstance(table["resamples"], bool) or table["resamples"] < 100:
            _fail("resamples", "must be an integer >= 100", table["resamples"])
        values["resamples"] = table["resamples"]
    if "reference" in table:
        if not isinstance(table["reference"], (list, tuple)) or not all(isinstance(r, str) for r in table["reference"]):
            _fail("reference", "must be a list of reference data set names", table["reference"])
        values["reference"] = tuple(table["reference"])
    if "figures" in table:
        figures = table["figures"]
        if not isinstance(figures, (list, tuple)) or not all(f in FIGURES for f in figures):
            _fail("figures", f"must be a list of any of {list(FIGURES)}", figures)
        values["figures"] = tuple(figures)
    if "parameter" in table:
        if not isinstance(table["parameter"], str) or not table["parameter"]:
            _fail("parameter", "must be a swept dotted key, such as 'base.reynolds'", table["parameter"])
        values["parameter"] = table["parameter"]
    for key in ("equilibrium_window", "lift_window"):
        if key in table:
            window = table[key]
            if not isinstance(window, (int, float)) or isinstance(window, bool) or not 0 < window <= 1:
                _fail(key, "must lie in (0, 1]", window)
            values[key] = float(window)
    return AnalysisSettings(**values)
