"""Simulated equilibria and distributions set against reference data, each comparison naming its source.

Matching: a reference row applies to a set of runs when every condition it states holds for them:
a value (``reynolds_number``, ``size_ratio``, ``distance_ratio``, ``aspect_ratio``, ``concentration``)
within ``MATCH_TOLERANCE`` (relative) of the runs' mean, a range (``*_min``, ``*_max``) holding it.
A condition the runs cannot supply (d/a of runs with several bodies, say) fails the match, and
the unmatched rows are reported with the reason.

- Equilibrium: the nearest simulated annulus (in a channel, on the reference's side of the
  centreline; where the runs found none there, the nearest annulus mirrored, y/w to 1 - y/w, as
  plane Poiseuille flow is symmetric about its centreline) against the reference value: difference
  (simulated minus reference) with the band shifted likewise, and whether the reference lies in
  the band.
  The difference is also given relative to the reference value and over the half width (the
  pipe's radius, half the channel's width): the paper's Table 2 states its "maximum 1% relative
  drift with respect to the channel half width" (section 3.2), the measure by which its own
  0.2785 is within 1% of Inamuro's 0.2745 (0.8%; relative to the value it is 1.5%).
- Trajectory: a body released within ``RELEASE_TOLERANCE`` of a reference trajectory's first
  point (in a channel also of its mirror image 1 - y/w, compared mirrored) against that
  trajectory at the reference's points that the run reached, interpolated linearly along the
  reference's abscissa (t*, or the axial travel x/R or x/w): the RMS and largest difference
  (simulated minus reference) and the difference at the last point reached, also relative to the
  reference value there (the plateau, where the run reached it).
- Distribution: total variation distance TV = 1/2 sum_i |p_i - q_i| between the bin probabilities
  p_i (simulation) and q_i (reference interpolated at the bin centres), both weighted by the bins'
  cross-section fractions and renormalised over the bins the reference covers; 0 for equal
  shapes, 1 for disjoint ones. Its band comes from the cluster bootstrap over runs. TV has a
  positive bias from sampling noise (a finite sample never matches exactly), so a band that
  excludes 0 is expected; compare distances, not zero.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from . import bootstrap, dimensionless
from .distributions import area_density
from .equilibrium import Equilibrium
from .lift import without_held_bodies
from .reference import CONDITION_NAMES, Reference, lift_zero_crossing

MATCH_TOLERANCE = 0.1
#: Largest distance in r/R or y/w between a body's release and a reference trajectory's first point
#: for the two to be compared.
RELEASE_TOLERANCE = 0.01
LATERAL_COLUMN = {"pipe": "r_over_R", "channel": "y_over_w", "duct": "y_over_w"}
#: The half width in units of each lateral column's scale: r/R is over the radius, y/w over the whole width.
HALF_WIDTH = {"pipe": 1.0, "channel": 0.5, "duct": 0.5}


def run_conditions(ds: xr.Dataset) -> dict[str, float]:
    """The runs' mean Re, a/R, d/a (one body per run: periodic length over a), aspect ratio and volume fraction (pipe)."""
    conditions = dict.fromkeys(CONDITION_NAMES, float("nan"))
    if "reynolds_number" in ds.variables or "reynolds_number" in ds.attrs:
        conditions["reynolds_number"] = float(dimensionless.physical(ds, "reynolds_number").mean())
    if "body_radii" not in ds.variables or not np.isfinite(ds["body_radii"].values).any():
        return conditions
    radii = ds["body_radii"]
    a = dimensionless.body_size(ds)
    conditions["size_ratio"] = float(dimensionless.size_ratio(ds).mean())
    conditions["aspect_ratio"] = float((radii.max("component") / radii.min("component")).mean())
    counts = ds["body_count"] if "body_count" in ds.variables else a.notnull().sum("body")
    if "length" in ds.variables and bool((counts == 1).all()):
        conditions["distance_ratio"] = float((ds["length"] / a.max("body")).mean())
    if dimensionless.domain_kind(ds) == "pipe" and "length" in ds.variables and "body_shape" in ds.variables:
        solid = (4 / 3 * np.pi * radii.prod("component", skipna=False)).where(ds["body_shape"] != "cylinder").sum("body")
        section = np.pi * ds["radius"] ** 2 * ds["length"]
        conditions["concentration"] = float((solid / section).mean())
    return conditions


def matches(row, conditions: dict[str, float], *, tolerance: float = MATCH_TOLERANCE) -> tuple[bool, str]:
    """Whether a reference row's stated conditions hold for runs with ``conditions``, and if not, why."""
    for name in CONDITION_NAMES:
        wanted = row.get(name, np.nan)
        low, high = row.get(f"{name}_min", np.nan), row.get(f"{name}_max", np.nan)
        have = conditions.get(name, np.nan)
        stated = np.isfinite(wanted) or np.isfinite(low) or np.isfinite(high)
        if not stated:
            continue
        if not np.isfinite(have):
            return False, f"the runs have no {name}"
        if np.isfinite(wanted) and abs(have - wanted) > tolerance * abs(wanted):
            return False, f"{name} {have:.4g} is not within {tolerance:.0%} of {wanted:g}"
        if np.isfinite(low) and have < low or np.isfinite(high) and have > high:
            return False, f"{name} {have:.4g} is outside [{low:g}, {high:g}]"
    return True, ""


@dataclass(frozen=True)
class _Comparison:
    """What every comparison names: the reference data set, its curve or row label, and where it comes from."""

    reference: str
    label: str
    source: str
    figure_or_table: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class EquilibriumComparison(_Comparison):
    """A simulated stable position set against one reference value; ``settled``: whether the bodies on
    the annulus compared have settled (``Equilibrium.annulus_settled``), and if not why not."""

    reference_value: float
    annulus: int
    simulated: float
    low: float
    high: float
    difference: float
    difference_low: float
    difference_high: float
    relative_difference: float
    difference_over_half_width: float
    inside: bool
    mirrored: bool = False
    settled: bool = True
    not_settled_because: str = ""


@dataclass(frozen=True)
class DistributionComparison(_Comparison):
    """A simulated distribution at one section set against a reference curve (total variation distance)."""

    section_label: str
    normalisation: str
    distance: float
    low: float
    high: float
    bins_used: int


@dataclass(frozen=True)
class TrajectoryComparison(_Comparison):
    """One body's trajectory set against a reference trajectory from the same release (simulated minus
    reference at the reference's points the run reached, along ``abscissa``)."""

    run_id: str
    body: int
    mirrored: bool
    release: float
    abscissa: str
    reached: float
    covered: float
    points: int
    rms_difference: float
    max_difference: float
    last_abscissa: float
    last_reference: float
    last_difference: float
    last_relative_difference: float


def trajectory_abscissa(reference: Reference, domain_kind: str) -> str | None:
    """The column a trajectory data set runs along for runs in ``domain_kind``: t*, or the travel over
    that domain's lateral scale (x/R in a pipe, x/w in a channel); None if it gives the other travel."""
    travel = "travel_over_R" if domain_kind == "pipe" else "travel_over_w"
    return next((c for c in ("t_star", travel) if c in reference.table.columns), None)


def _abscissa(ds: xr.Dataset, name: str, like: xr.DataArray) -> np.ndarray:
    """Each body's t* or axial travel over R (or w) per sample, as a (run, body, time) array."""
    if name == "t_star":
        values = dimensionless.dimensionless_time(ds).broadcast_like(like)
    else:
        values = dimensionless.dimensionless_travel(ds)
    return values.transpose("run", "body", "time").values


def compare_trajectory(ds: xr.Dataset, reference: Reference) -> tuple[list[TrajectoryComparison], list[dict]]:
    """Each free body of a collection (dims run, body, time) released at the start of one of the
    reference's trajectories against it (module docstring), and the trajectories no body was compared with.

    A trajectory applies to a run when its first row's conditions hold for that run (``matches``).
    """
    if reference.kind != "trajectory":
        raise ValueError(f"{reference.path}: compare_trajectory needs a trajectory data set")
    kind = dimensionless.domain_kind(ds)
    column = LATERAL_COLUMN.get(kind)
    if reference.lateral != column:
        return [], [{"reference": reference.name, "label": "", "reason": f"it gives {reference.lateral}, the runs {column}"}]
    name = trajectory_abscissa(reference, kind)
    if name is None:
        given = next(c for c in ("travel_over_R", "travel_over_w") if c in reference.table.columns)
        return [], [{"reference": reference.name, "label": "",
                     "reason": f"its abscissa {given} does not apply to a {kind}"}]
    ds = without_held_bodies(ds)
    lateral_da = dimensionless.lateral_position(ds)
    lateral = lateral_da.transpose("run", "body", "time").values
    along = _abscissa(ds, name, lateral_da)
    run_ids = ds["run_id"].values if "run_id" in ds.variables else np.arange(ds.sizes["run"]).astype(str)
    conditions = [run_conditions(ds.isel(run=[r])) for r in range(ds.sizes["run"])]
    compared, unmatched = [], []
    for label, curve in reference.table.groupby("label"):
        curve = curve.sort_values(name)
        x_ref, y_ref = curve[name].to_numpy(), curve[column].to_numpy()
        first = curve.iloc[0].to_dict()
        found = 0
        for r, b in np.argwhere(np.isfinite(lateral).any(axis=-1)):
            if not matches(first, conditions[r])[0]:
                continue
            ok = np.isfinite(lateral[r, b]) & np.isfinite(along[r, b])
            y, x = lateral[r, b][ok], along[r, b][ok]
            mirrored = kind != "pipe" and abs((1.0 - y[0]) - y_ref[0]) < abs(y[0] - y_ref[0])
            if mirrored:
                y = 1.0 - y
            if abs(y[0] - y_ref[0]) > RELEASE_TOLERANCE or len(x) < 2 or np.any(np.diff(x) < 0):
                continue
            inside = x_ref <= x[-1]
            if not inside.any():
                continue
            difference = np.interp(x_ref[inside], x, y) - y_ref[inside]
            last = int(np.flatnonzero(inside)[-1])
            span = x_ref[-1] - x_ref[0]
            compared.append(TrajectoryComparison(
                reference=reference.name, label=label, source=first["source"], figure_or_table=first["figure_or_table"],
                run_id=str(run_ids[r]), body=int(b), mirrored=bool(mirrored), release=float(y[0]), abscissa=name,
                reached=float(x[-1]), covered=float(min(1.0, (x[-1] - x_ref[0]) / span)) if span > 0 else 1.0,
                points=int(inside.sum()), rms_difference=float(np.sqrt(np.mean(difference**2))),
                max_difference=float(difference[np.argmax(np.abs(difference))]), last_abscissa=float(x_ref[last]),
                last_reference=float(y_ref[last]), last_difference=float(difference[-1]),
                last_relative_difference=float(difference[-1] / y_ref[last])))
            found += 1
        if not found:
            unmatched.append({"reference": reference.name, "label": label,
                              "reason": f"no free body released within {RELEASE_TOLERANCE:g} of {y_ref[0]:g} "
                                        f"under its conditions"})
    return compared, unmatched


def _rows(reference: Reference) -> list[dict]:
    return reference.table.to_dict("records")


def _same_side(position: float, value: float, domain_kind: str) -> bool:
    """Whether a stable ``position`` lies on the side of the centreline y/w = 0.5 of a reference
    ``value`` (always in a pipe, where r/R has one side)."""
    return domain_kind == "pipe" or (position - 0.5) * (value - 0.5) >= 0


def _facing(annuli: list, value: float, domain_kind: str) -> tuple[list[tuple[int, float, float, float]], bool]:
    """The annuli on the side of ``value`` as (index, position, low, high): as found where any lies
    there, otherwise (a channel's runs released on one side only) all of them mirrored to 1 - y/w,
    with ``True``."""
    found = [(i, a.position, a.position_low, a.position_high) for i, a in enumerate(annuli)]
    same_side = [f for f in found if _same_side(f[1], value, domain_kind)]
    if same_side:
        return same_side, False
    return [(i, 1.0 - p, 1.0 - high, 1.0 - low) for i, p, low, high in found], True


def compare_equilibrium(equilibrium: Equilibrium, reference: Reference, conditions: dict[str, float], domain_kind: str
                        ) -> tuple[list[EquilibriumComparison], list[dict]]:
    """Comparisons with the rows of an equilibrium (or lift-profile: its zero crossing) data set, and the unmatched rows."""
    column = LATERAL_COLUMN.get(domain_kind)
    if reference.kind not in ("equilibrium", "lift_profile"):
        raise ValueError(f"{reference.path}: compare_equilibrium needs an equilibrium or lift_profile data set")
    if reference.lateral != column:
        return [], [{"reference": reference.name, "label": "", "reason": f"it gives {reference.lateral}, the runs {column}"}]
    rows = _rows(reference)
    if reference.kind == "lift_profile":
        rows = [rows[0] | {column: lift_zero_crossing(reference), "label": f"{rows[0]['label']}, zero crossing"}]
    compared, unmatched = [], []
    for row in rows:
        ok, reason = matches(row, conditions)
        if not ok or not equilibrium.annuli:
            unmatched.append({"reference": reference.name, "label": row["label"], "reason": reason or "no annulus found"})
            continue
        value = float(row[column])
        facing, mirrored = _facing(equilibrium.annuli, value, domain_kind)
        nearest, position, low, high = min(facing, key=lambda f: abs(f[1] - value))
        settled, why = equilibrium.annulus_settled(nearest)
        compared.append(EquilibriumComparison(
            reference=reference.name, label=row["label"], source=row["source"], figure_or_table=row["figure_or_table"],
            reference_value=value, annulus=nearest, simulated=position, low=low, high=high,
            difference=position - value, difference_low=low - value, difference_high=high - value,
            relative_difference=(position - value) / value,
            difference_over_half_width=(position - value) / HALF_WIDTH[domain_kind],
            inside=bool(low <= value <= high), mirrored=mirrored, settled=settled, not_settled_because=why))
    return compared, unmatched


def _total_variation(p_weights: np.ndarray, q_weights: np.ndarray) -> np.ndarray:
    """1/2 sum |p - q| of weights renormalised along the last axis."""
    with np.errstate(invalid="ignore", divide="ignore"):
        p = p_weights / p_weights.sum(axis=-1, keepdims=True)
        q = q_weights / q_weights.sum(axis=-1, keepdims=True)
    return 0.5 * np.abs(p - q).sum(axis=-1)


def compare_distribution(distribution: xr.Dataset, reference: Reference, domain_kind: str,
                         conditions: dict[str, float] | None = None, *, seed=0
                         ) -> tuple[list[DistributionComparison], list[dict]]:
    """TV distance, with a cluster-bootstrap band, between each reference curve and the distribution at its section.

    With ``conditions`` (``run_conditions`` of the runs), a curve applies only if its first row's
    conditions hold for them.
    """
    column = LATERAL_COLUMN.get(domain_kind)
    if reference.kind != "distribution":
        raise ValueError(f"{reference.path}: compare_distribution needs a distribution data set")
    if reference.lateral != column:
        return [], [{"reference": reference.name, "label": "", "reason": f"it gives {reference.lateral}, the runs {column}"}]
    section_column = "L" if "L" in reference.table.columns else "t_star"
    kinds = distribution["section_kind"].values
    values = np.where(kinds == "L", distribution["section_value"].values, distribution["section_t_star"].values)
    wanted_kind = "L" if section_column == "L" else "time"
    centres, measure = distribution["bin_centre"].values, distribution["bin_measure"].values
    counts = distribution["run_counts"].transpose("run", "section", "bin").values
    initial = distribution["initial_run_counts"].transpose("run", "bin").values
    confidence, method = distribution.attrs["confidence"], distribution.attrs["method"]
    compared, unmatched = [], []
    for (label, at, normalisation), curve in reference.table.groupby(["label", section_column, "normalisation"]):
        applies, reason = matches(curve.iloc[0].to_dict(), conditions) if conditions is not None else (True, "")
        if not applies:
            unmatched.append({"reference": reference.name, "label": label, "reason": reason})
            continue
        hits = np.flatnonzero((kinds == wanted_kind) & np.isclose(values, at, rtol=1e-2, atol=1e-3))
        if not len(hits):
            unmatched.append({"reference": reference.name, "label": label,
                              "reason": f"no section at {section_column} = {at:g} in the campaign"})
            continue
        s = int(hits[0])
        curve = curve.sort_values(column)
        target = np.interp(centres, curve[column], curve["density"], left=np.nan, right=np.nan)
        relative = normalisation == "relative_to_initial"
        used = np.isfinite(target) & np.isfinite(distribution["relative" if relative else "density"].values[s])
        if used.sum() < 2:
            unmatched.append({"reference": reference.name, "label": label, "reason": "fewer than 2 bins in common"})
            continue
        q = np.clip(target[used], 0, None) * measure[used]
        n_runs = counts.shape[0]

        def statistic(indices, s=s, used=used, q=q, relative=relative):
            weights = bootstrap.run_multiplicities(indices, n_runs)
            density = area_density(np.tensordot(weights, counts[:, s, :], axes=([-1], [0])), measure)
            if relative:
                start = area_density(np.tensordot(weights, initial, axes=([-1], [0])), measure)
                with np.errstate(invalid="ignore", divide="ignore"):
                    density = density / start
            return _total_variation(density[..., used] * measure[used], q)[None, ...]

        band = bootstrap.cluster_bootstrap(statistic, n_runs, confidence=confidence, method=method,
                                           resamples=distribution.attrs["resamples"], seed=seed)
        first = curve.iloc[0]
        compared.append(DistributionComparison(
            reference=reference.name, label=label, source=first["source"], figure_or_table=first["figure_or_table"],
            section_label=str(distribution["section_label"].values[s]), normalisation=normalisation,
            distance=float(band.estimate[0]), low=float(band.low[0]), high=float(band.high[0]), bins_used=int(used.sum())))
    return compared, unmatched


def compare_inner_annulus(groups: list[tuple[object, Equilibrium, dict]], reference: Reference) -> list[dict]:
    """For each group of runs (value, equilibrium, conditions) and each onset row of matching a/R: is an inner annulus
    expected (Re above the onset) and was one found (two or more annuli)? Only settled bodies test it
    (``Equilibrium.settled``): bodies still migrating from either side stand apart as two "annuli" too, so
    where they have not settled ``agrees`` is None and ``not_settled_because`` says why."""
    if reference.kind != "inner_annulus_onset":
        raise ValueError(f"{reference.path}: compare_inner_annulus needs an inner_annulus_onset data set")
    checks = []
    for value, equilibrium, conditions in groups:
        settled, why = equilibrium.settled()
        for row in _rows(reference):
            size_only = {k: row.get(k, np.nan) for k in ("size_ratio", "size_ratio_min", "size_ratio_max")}
            ok, reason = matches(size_only, conditions)
            reynolds = conditions.get("reynolds_number", np.nan)
            expected = bool(reynolds > row["reynolds_number"]) if np.isfinite(reynolds) else None
            found = len(equilibrium.annuli) >= 2
            checks.append({"reference": reference.name, "label": row["label"], "source": row["source"],
                           "figure_or_table": row["figure_or_table"], "group": value, "reynolds_number": reynolds,
                           "onset_reynolds_number": float(row["reynolds_number"]), "applies": ok, "reason": reason,
                           "inner_annulus_expected": expected, "inner_annulus_found": found,
                           "settled": settled, "not_settled_because": why,
                           "agrees": (expected == found) if ok and expected is not None and settled else None})
    return checks
