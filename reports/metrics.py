"""Every number a report shows, computed once from a collection: distributions, equilibria, comparisons, lift
profiles of held bodies, the bodies' slip and spin, profile errors.

The report's figures and HTML read these results; ``metrics.json`` is their JSON form.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

import analysis
from analysis import dimensionless, sections
from analysis.reference import Reference
from analysis.settings import PAPER_SECTIONS, AnalysisSettings


@dataclass
class Results:
    """The analysis behind one report.

    ``distributions`` holds (parameter value, distribution, band-width curve) per group of runs that
    share the swept parameter's value (one group, "all runs", without a parameter); ``groups`` holds
    (value, equilibrium, conditions) likewise for a swept parameter. Bodies held at a lateral
    position enter ``lift`` (``analysis.lift_profile``) and ``lift_crossings``, not the distributions
    and equilibria: their position is imposed, not reached. ``motion`` holds each moving body's late-time slip
    and spin against the undisturbed flow at its centre (``analysis.motion_summary``).
    """

    collection: xr.Dataset
    settings: AnalysisSettings
    references: list[Reference]
    parameter: str | None
    figures: tuple[str, ...]
    distributions: list[tuple[object, xr.Dataset, xr.DataArray]] = field(default_factory=list)
    overall: analysis.Equilibrium | None = None
    groups: list[tuple[object, analysis.Equilibrium, dict]] = field(default_factory=list)
    comparisons: dict = field(default_factory=dict)
    velocity_errors: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    lift: xr.Dataset | None = None
    lift_crossings: tuple[analysis.LiftCrossing, ...] = ()
    motion: list[dict] = field(default_factory=list)


def has_bodies(collection: xr.Dataset) -> bool:
    """Whether the campaign's runs hold bodies with a lateral position."""
    return ("body_travel" in collection.variables and collection.sizes.get("body", 0) > 0
            and "lateral_variable" in collection.attrs and bool(np.isfinite(collection["body_travel"].values).any()))


def _last_common_time(collection: xr.Dataset) -> float:
    """The latest time every run has sampled [s]."""
    sampled = collection["kinetic_energy"].notnull() if "kinetic_energy" in collection else collection["time"].notnull()
    return float(collection["time"].where(sampled).max("time").min())


def choose_sections(collection: xr.Dataset, settings: AnalysisSettings) -> tuple[tuple[float, ...], tuple[float, ...], list[str]]:
    """Sections (L) and times [s] to take distributions at, and notes on the choice.

    Given ones are used as they are. Otherwise a pipe gets the paper's Fig. 6 sections that at least
    one body reaches (plus the last common time if none past L = 0 is reached), a channel the first
    and last common sample times.
    """
    if settings.sections is not None or settings.times is not None:
        return settings.sections or (), settings.times or (), []
    end = _last_common_time(collection)
    if dimensionless.domain_kind(collection) != "pipe":
        return (), (0.0, end), [f"no sections or times given: distributions at t = 0 and t = {end:.4g} s"]
    reached = sections.lateral_at_sections(collection, PAPER_SECTIONS).notnull().any(("run", "body")).values
    chosen = tuple(L for L, ok in zip(PAPER_SECTIONS, reached) if ok)
    notes = [f"no sections given: the paper's Fig. 6 sections reached by at least one body, L = "
             f"{', '.join(f'{L:g}' for L in chosen)}"]
    if [L for L, ok in zip(PAPER_SECTIONS, reached) if not ok]:
        notes.append("not reached by any body: L = " + ", ".join(f"{L:g}" for L, ok in zip(PAPER_SECTIONS, reached) if not ok))
    if len(chosen) <= 1:
        notes.append(f"no body travelled past L = 0: added the last common time t = {end:.4g} s")
        return chosen, (end,), notes
    return chosen, (), notes


def choose_figures(collection: xr.Dataset, settings: AnalysisSettings, parameter: str | None) -> tuple[tuple[str, ...], list[str]]:
    """The figures to draw: those asked for (or all) that the data allow, and notes on asked-for ones left out."""
    bodies = has_bodies(collection)
    free = has_bodies(analysis.without_held_bodies(collection))
    possible = {
        "trajectories": bodies,
        "distributions": free,
        "stable_position": free and parameter is not None,
        "velocity_profile": "velocity_profile" in collection.variables and dimensionless.domain_kind(collection) != "box",
        "lift_profile": bodies and analysis.has_held_bodies(collection),
    }
    every_body_held = bodies and not free
    held = "every body is held at its lateral position"
    why = {"trajectories": "the runs have no bodies", "distributions": held if every_body_held else "the runs have no bodies",
           "stable_position": held if every_body_held else "no bodies or no swept parameter",
           "velocity_profile": "no velocity profile across walls (box domain)",
           "lift_profile": "no body is held at its lateral position (body_motion 'lateral_held...')"}
    wanted = settings.figures or tuple(possible)
    notes = [f"figure {name!r} left out: {why[name]}" for name in settings.figures or () if not possible[name]]
    return tuple(name for name in wanted if possible[name]), notes


def choose_parameter(collection: xr.Dataset, settings: AnalysisSettings) -> tuple[str | None, list[str]]:
    """The swept parameter of the stable-position figure: the one asked for, else the only one swept.

    A sweep key that takes a single value in the collection (a sweep of one, as a scale that varies
    another key keeps a release position fixed) is not swept.
    """
    swept = [p for p in json.loads(collection.attrs.get("parameters", "[]"))
             if p in collection.coords and len(set(np.ravel(collection[p].values).tolist())) > 1]
    if settings.parameter is not None:
        if settings.parameter not in collection.coords:
            raise ValueError(f"manifest.json analysis.parameter: {settings.parameter!r} is not a parameter of the "
                             f"campaign (its parameters: {swept})")
        return settings.parameter, []
    if len(swept) == 1:
        return swept[0], []
    return None, ([f"several swept parameters {swept} and no analysis.parameter: no stable-position figure"]
                  if len(swept) > 1 else [])


def velocity_errors(collection: xr.Dataset) -> list[dict]:
    """Per run at its last sample: the relative L2 difference between the measured and analytic
    velocity profile; the flow-rate ratio, the bulk velocity over V (where the run sampled it, else
    the measured profile's flux over the analytic one's, bins weighted by their radius in a pipe):
    below 1 where bodies obstruct a flow that a fixed body force drives, 1 where the flow rate is
    held; and the drive ratio, the mean driving acceleration over the run's second half over the
    starting one (1 under a fixed force; above 1 where a held flow rate needs more)."""
    if "analytic_velocity_profile" not in collection.variables:
        return []
    pipe = dimensionless.domain_kind(collection) == "pipe"
    errors = []
    for r in range(collection.sizes["run"]):
        run = collection.isel(run=r)
        measured, exact = run["velocity_profile"].values, run["analytic_velocity_profile"].values
        sampled = np.flatnonzero(np.isfinite(measured).any(axis=1))
        if not len(sampled):
            continue
        last = sampled[-1]
        ok = np.isfinite(measured[last]) & np.isfinite(exact[last])
        norm = math.sqrt(float(np.sum(exact[last][ok] ** 2)))
        error = math.sqrt(float(np.sum((measured[last][ok] - exact[last][ok]) ** 2))) / norm if norm > 0 else float("nan")
        weight = run["profile_coordinate"].values[ok] if pipe else np.ones(int(ok.sum()))
        flux = float(np.sum(weight * exact[last][ok]))
        ratio = float(np.sum(weight * measured[last][ok])) / flux if flux else float("nan")
        bulk = _at_last_sample(run, "bulk_velocity", sampled)
        if math.isfinite(bulk) and "mean_velocity" in run.coords:
            ratio = bulk / float(run["mean_velocity"])
        errors.append({"run_id": str(run["run_id"].values), "time": float(collection["time"].values[last]),
                       "relative_l2_error": error, "flow_rate_ratio": ratio, "drive_ratio": _drive_ratio(run, sampled)})
    return errors


def _at_last_sample(run: xr.Dataset, name: str, sampled: np.ndarray) -> float:
    """The run's ``name`` at its last sample, NaN where the dataset lacks it."""
    if name not in run.variables:
        return float("nan")
    return float(run[name].values[sampled[-1]])


def _drive_ratio(run: xr.Dataset, sampled: np.ndarray) -> float:
    """Mean driving acceleration over the second half of the run's samples over body_force_x (NaN without them)."""
    if "drive_acceleration" not in run.variables or "body_force_x" not in run.coords:
        return float("nan")
    values = run["drive_acceleration"].values[sampled[len(sampled) // 2:]]
    values = values[np.isfinite(values)]
    start = float(run["body_force_x"])
    return float(np.mean(values)) / start if len(values) and start else float("nan")


#: The bodies' motions whose slip and spin a report shows: every one but "fixed" (a body held in place does not move),
#: and "" of runs that predate body_motion, shown as "not recorded".
MOVING = ("free", "no_rotation", "lateral_held", "lateral_held_no_rotation", "")
#: What ``motion_rows`` gives of each body.
MOTION_VALUES = ("lateral_position", "shear_reynolds_number", "slip_ratio", "faxen_slip_ratio", "spin_ratio",
                 "inertial_spin_ratio")


def motion_rows(collection: xr.Dataset, window: float) -> list[dict]:
    """Per moving body of a pipe or channel run, its late-time slip and spin and the theories' yardsticks
    (``analysis.motion``); none for other domains."""
    if (not has_bodies(collection) or dimensionless.domain_kind(collection) not in ("pipe", "channel")
            or "analytic_velocity_profile" not in collection.variables):
        return []
    summary = analysis.motion_summary(collection, window=window)
    motions = summary["motion"].values if "motion" in summary else np.full(summary["slip_ratio"].shape, "")
    shapes = np.broadcast_to(collection["body_shape"].values, summary["slip_ratio"].shape)
    rows = []
    for r in range(summary.sizes["run"]):
        for b in range(summary.sizes["body"]):
            motion = str(motions[r, b])
            if motion not in MOVING or not math.isfinite(float(summary["lateral_position"].values[r, b])):
                continue
            rows.append({"run_id": str(collection["run_id"].values[r]), "body": b, "motion": motion or "not recorded",
                         "shape": str(shapes[r, b]), **{name: float(summary[name].values[r, b]) for name in MOTION_VALUES}})
    return rows


def motion_groups(rows: list[dict]) -> list[dict]:
    """The medians of ``motion_rows`` per motion and shape, with the number of bodies."""
    groups = []
    for key in sorted({(row["motion"], row["shape"]) for row in rows}):
        members = [row for row in rows if (row["motion"], row["shape"]) == key]
        groups.append({"motion": key[0], "shape": key[1], "bodies": len(members),
                       **{name: _median(row[name] for row in members) for name in MOTION_VALUES}})
    return groups


def campaign_seed(collection: xr.Dataset) -> int:
    """The campaign's seed, which also seeds every bootstrap of its report (0 when the manifest has none)."""
    text = str(collection.attrs.get("campaign_seed", ""))
    return int(text) if text.lstrip("-").isdigit() else 0


def run_groups(collection: xr.Dataset, parameter: str | None) -> list[tuple[object, np.ndarray]]:
    """(value, run indices) of each value of the swept parameter in sorted order; ("all runs", all) without one."""
    if parameter is None:
        return [("all runs", np.arange(collection.sizes["run"]))]
    values = collection[parameter].values
    ordered = sorted(set(values.tolist()), key=lambda v: (isinstance(v, str), v))
    return [(value, np.flatnonzero(values == value)) for value in ordered]


def _median(values) -> float:
    """Median of the finite ``values``; NaN if there are none."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else float("nan")


def velocity_summary(results: Results) -> dict:
    """Per-run velocity-profile errors and, per group of runs, their median and maximum."""
    if not results.velocity_errors:
        return {}
    by_run = {e["run_id"]: e for e in results.velocity_errors}
    groups = []
    for value, runs in run_groups(results.collection, results.parameter):
        found = [by_run[i] for i in results.collection["run_id"].values[runs] if i in by_run]
        finite = [e["relative_l2_error"] for e in found if math.isfinite(e["relative_l2_error"])]
        groups.append({"value": value, "runs": len(found),
                       "median_relative_l2_error": float(np.median(finite)) if finite else float("nan"),
                       "max_relative_l2_error": float(np.max(finite)) if finite else float("nan"),
                       "median_flow_rate_ratio": _median(e["flow_rate_ratio"] for e in found),
                       "median_drive_ratio": _median(e["drive_ratio"] for e in found)})
    return {"runs": results.velocity_errors, "groups": groups}


def _compare(results: Results) -> dict:
    """Comparisons with every reference data set, each keeping its source."""
    kind = dimensionless.domain_kind(results.collection)
    equilibrium_rows, distribution_rows, inner_rows, trajectory_rows, unmatched, shown = [], [], [], [], [], []
    targets = results.groups or [("all runs", results.overall, analysis.run_conditions(results.collection))]
    conditions = {value: c for value, _, c in targets}
    for reference in results.references:
        if reference.kind in ("equilibrium", "lift_profile"):
            for value, equilibrium, group_conditions in targets:
                compared, missed = analysis.compare_equilibrium(equilibrium, reference, group_conditions, kind)
                equilibrium_rows += [c.to_dict() | {"group": value} for c in compared]
                unmatched += [m | {"group": value} for m in missed]
        elif reference.kind == "distribution":
            for value, distribution, _ in results.distributions:
                compared, missed = analysis.compare_distribution(distribution, reference, kind, conditions[value],
                                                                 seed=campaign_seed(results.collection))
                distribution_rows += [c.to_dict() | {"group": value} for c in compared]
                unmatched += [m | {"group": value} for m in missed]
        elif reference.kind == "inner_annulus_onset":
            inner_rows += analysis.compare_inner_annulus(targets, reference)
        elif reference.kind == "trajectory":
            first = reference.table.iloc[0].to_dict()
            if ("trajectories" in results.figures and reference.lateral == analysis.compare.LATERAL_COLUMN.get(kind)
                    and analysis.compare.trajectory_abscissa(reference, kind) is not None
                    and any(analysis.compare.matches(first, c)[0] for _, _, c in targets)):
                shown.append({"reference": reference.name, "sources": reference.sources(),
                              "where": "trajectories figure"})
            compared, missed = analysis.compare_trajectory(results.collection, reference)
            trajectory_rows += [c.to_dict() for c in compared]
            unmatched += missed
    return {"equilibrium": equilibrium_rows, "distribution": distribution_rows, "inner_annulus": inner_rows,
            "trajectory": trajectory_rows, "shown_in_figures": shown, "unmatched": unmatched}


def progress_notes(collection: xr.Dataset) -> list[str]:
    """A note naming the runs still in progress, and one naming the runs that diverged, with how far
    each had come (t*, of its end), since every number of the report then describes their
    trajectories so far; none when all are done."""
    notes = []
    for flag, what in (("in_progress", "runs still in progress, collected to their last checkpoint"),
                       ("diverged", "runs that diverged, collected up to the divergence")):
        if flag not in collection or not int(collection[flag].sum()):
            continue
        part = collection.isel(run=np.flatnonzero(collection[flag].values))
        ends = np.array([json.loads(str(c))["time"]["end_time"] for c in part["config_json"].values])
        reached, label = part["simulated_time"].values, "t [s]"
        if dimensionless.domain_kind(part) != "box":
            per_second = (dimensionless.physical(part, "mean_velocity") / dimensionless.reynolds_length(part)).values
            reached, ends, label = reached * per_second, ends * per_second, "t*"
        runs = ", ".join(f"{rid} to {label} = {t:.3g} of {end:.3g}"
                         for rid, t, end in zip(part["run_id"].values, reached, ends))
        notes.append(f"{what}: {runs}; their positions, stable positions and distributions are those of the "
                     "trajectories so far")
    return notes


def analyse(collection: xr.Dataset, settings: AnalysisSettings, references: list[Reference]) -> Results:
    """Run every analysis the settings and the data call for."""
    parameter, notes = choose_parameter(collection, settings)
    figures, figure_notes = choose_figures(collection, settings, parameter)
    results = Results(collection=collection, settings=settings, references=references, parameter=parameter,
                      figures=figures, notes=progress_notes(collection) + notes + figure_notes)
    seed = campaign_seed(collection)
    options = dict(confidence=settings.confidence, method=settings.bootstrap_method, resamples=settings.resamples,
                   seed=seed)
    if has_bodies(collection) and analysis.has_held_bodies(collection):
        results.lift = analysis.lift_profile(collection, window=settings.lift_window, confidence=settings.confidence)
        results.lift_crossings = analysis.lift_equilibria(results.lift, seed=seed)
        results.notes.append(f"{results.lift.sizes['held']} bodies held at their lateral position enter the lift "
                             "profile only, not the distributions and stable positions")
        if results.lift.attrs["force_variable"] == "body_force":
            results.notes.append("the lift is taken from the force at the sample instants (body_force): these runs "
                                 "predate body_mean_force, the force averaged over each sample interval")
    free = analysis.without_held_bodies(collection)
    if has_bodies(free):
        sections_at, times, section_notes = choose_sections(free, settings)
        results.notes += section_notes
        for value, runs in run_groups(free, parameter):
            group = free.isel(run=runs)
            if not has_bodies(group):
                continue                     # every body of these runs is held
            distribution = analysis.radial_distribution(group, sections_at=sections_at, times=times,
                                                        bins=settings.bins, **options)
            curve = analysis.band_width_curve(distribution, resamples=min(settings.resamples, 500), subsamples=4,
                                              seed=seed)
            results.distributions.append((value, distribution, curve))
            if parameter is not None:
                equilibrium = analysis.equilibrium(group, window=settings.equilibrium_window, **options)
                results.groups.append((value, equilibrium, analysis.run_conditions(group)))
        results.overall = analysis.equilibrium(free, window=settings.equilibrium_window, **options)
        results.comparisons = _compare(results)
    results.velocity_errors = velocity_errors(collection)
    results.motion = motion_rows(collection, settings.equilibrium_window)
    return results


def _distribution_metrics(distribution: xr.Dataset) -> list[dict]:
    rows = []
    for s in range(distribution.sizes["section"]):
        section = distribution.isel(section=s)
        rows.append({
            "label": str(section["section_label"].values), "kind": str(section["section_kind"].values),
            "value": float(section["section_value"]), "t_star": float(section["section_t_star"]),
            "bodies": int(section["bodies"]), "runs": int(section["runs"]),
            **{name: section[name].values.tolist() for name in
               ("density", "density_low", "density_high", "relative", "relative_low", "relative_high")},
        })
    return rows


def lift_metrics(results: Results) -> dict:
    """The lift profile's rows and its sign changes, with how they were computed."""
    profile = results.lift
    names = ("reynolds_number", "size_ratio", "position", "lift", "lift_low", "lift_high", "lift_standard_error",
             "lift_drift", "samples", "batches")
    rows = [{"run_id": str(profile["run_id"].values[i]), "body": int(profile["body"].values[i]),
             "motion": str(profile["motion"].values[i]), **{name: profile[name].values[i].item() for name in names}}
            for i in range(profile.sizes["held"])]
    return {"lateral": profile.attrs["lateral_label"], "window": profile.attrs["window"],
            "batches": profile.attrs["batches"], "confidence": profile.attrs["confidence"],
            "normalisation": profile.attrs["normalisation"], "profile": rows,
            "crossings": [crossing.to_dict() for crossing in results.lift_crossings]}


def to_metrics(results: Results, provenance: dict, figure_files: dict[str, str]) -> dict:
    """The JSON-ready metrics of a report (NaN as null)."""
    collection = results.collection
    metrics = {
        "provenance": provenance,
        "settings": results.settings.to_dict() | {"parameter_used": results.parameter},
        "domain": {"kind": dimensionless.domain_kind(collection),
                   "lateral": dimensionless.lateral_label(collection) if dimensionless.domain_kind(collection) != "box" else None,
                   "reynolds_numbers": sorted(set(np.round(collection["reynolds_number"].values, 6).tolist()))
                   if "reynolds_number" in collection.coords else [],
                   "bodies": int(collection["body_count"].sum()),
                   "spacings": sorted({json.loads(str(c)).get("spacing") for c in collection["config_json"].values}
                                      - {None}) if "config_json" in collection else [],
                   "markers_per_run": sorted({int(f + b) for f, b in zip(collection["fluid_markers"].values,
                                                                           collection["boundary_markers"].values)})
                   if "fluid_markers" in collection else []},
        "notes": results.notes,
        "figures": figure_files,
        "velocity_profile": velocity_summary(results),
    }
    if results.lift is not None:
        metrics["lift"] = lift_metrics(results)
    if results.motion:
        metrics["motion"] = {"window": results.settings.equilibrium_window, "groups": motion_groups(results.motion),
                             "bodies": results.motion}
    if results.distributions:
        first = results.distributions[0][1]
        metrics["distributions"] = {
            "parameter": results.parameter,
            "bins": {"lower": first["bin_lower"].values.tolist(), "upper": first["bin_upper"].values.tolist(),
                     "centre": first["bin_centre"].values.tolist()},
            "normalisation": "bodies per unit cross-section area over all bodies, in units of the whole section "
                             "(uniform = 1); relative: over the same runs' density at t = 0",
            "groups": [{"value": value, "sections": _distribution_metrics(distribution)}
                       for value, distribution, _ in results.distributions],
        }
        metrics["band_width"] = {
            "groups": [{"value": value, "runs": curve["runs"].values.tolist(),
                        "sections": [{"label": str(label), "mean_width": widths.tolist()}
                                     for label, widths in zip(curve["section_label"].values, curve.values)]}
                       for value, _, curve in results.distributions]}
        metrics["equilibrium"] = {"all_runs": results.overall.to_dict(),
                                  "parameter": results.parameter,
                                  "groups": [{"value": value, "conditions": conditions, **eq.to_dict()}
                                             for value, eq, conditions in results.groups]}
        metrics["comparisons"] = results.comparisons
    return jsonable(metrics)


def jsonable(value):
    """``value`` with numpy scalars as Python numbers, tuples as lists and NaN or inf as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
