"""The cost of a campaign before running it: markers, steps, marker-evaluations and GPU-hours.

markers: ``solver.geometry.build_markers(config).count`` (exact); steps: per sample interval,
ceil(interval / dt) with dt the fixed time step or the stable step of the developed flow
(``step_limits`` at |v|max = V_max and |a|max = |f|); marker-evaluations = markers x
EVALUATIONS_PER_STEP (of the run's integrator) x steps; GPU-hours = marker-evaluations / rate, the rate measured by
benchmarks/throughput.py (interpolated in log-log by marker count) or the one at which a store's
finished runs ran (``store_rate``), or an assumed default. Runs
are packed into batches as ``pinch run`` packs them (ensemble.batching), and a run's rate is the
rate at its batch's total markers: a batch advances all its runs at once.

A measured rate belongs to the integration scheme it was measured with: a step bins, sorts and
integrates once whatever its evaluations, so a scheme of one evaluation a step makes fewer
evaluations a second than the midpoint rule's two (on one CPU core an Adams-Bashforth step took
0.60 of a midpoint step, not 0.50: README, "The time step"). A run whose scheme the rate has no
measurement of is costed at another scheme's rate, and the table says so and which way it errs.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

#: Marker-evaluations per second assumed when no benchmark is found: an H100 at the plain Warp rate
#: of about 1e6 markers (DESIGN.md, "Cost model").
DEFAULT_RATE = 2.0e8
BENCHMARK_DIR = Path("reports") / "benchmarks"


@dataclass(frozen=True)
class Rate:
    """Marker-evaluations per second as a function of the marker count for each integration scheme
    it was measured with (the key None: any scheme, a rate given by hand), and where it comes from."""

    source: str
    curves: dict[str | None, Callable[[int], float]]

    def measured_with(self, integrator: str) -> bool:
        """Whether the rate holds a measurement for ``integrator`` (or is one for every scheme)."""
        return None in self.curves or integrator in self.curves

    def stand_in(self, integrator: str) -> str | None:
        """The scheme whose rate a run of ``integrator`` is costed at: itself, or (not measured) the
        midpoint rule's, else the first measured; None for a rate of any scheme."""
        if None in self.curves:
            return None
        if integrator in self.curves:
            return integrator
        return "midpoint" if "midpoint" in self.curves else next(iter(self.curves))

    def at(self, markers: int, integrator: str = "midpoint") -> float:
        """Marker-evaluations per second of a run (or batch) of ``markers`` stepped by ``integrator``."""
        return self.curves[self.stand_in(integrator)](markers)


@dataclass(frozen=True)
class Cost:
    run_id: str
    markers: int
    steps: int
    evaluations: float
    gpu_hours: float
    batch: int          # index of the run's batch, in the order pinch run submits them
    batch_markers: int  # the batch's total markers, at which the rate is taken
    limit: str = ""     # what sets the step: "acoustic", "viscous", "force" or "fixed" (step_limit)


def _developed_flow_limits(config):
    from solver.simulation import step_limits

    return step_limits(config, config.reference_velocity, float(np.linalg.norm(config.body_force)))


def step_limit(config) -> str:
    """Which limit sets the developed flow's step: "acoustic", "viscous" or "force" (solver.simulation.step_limits),
    or "fixed" (time.fixed_time_step). A run whose step is the viscous limit gains nothing from a larger C,
    and under the Adams-Bashforth scheme takes 5.2 times the steps of the midpoint rule's viscous limit
    (solver.integrator.VISCOUS_STABILITY)."""
    return "fixed" if config.time.fixed_time_step else _developed_flow_limits(config).binding


def steps(config) -> int:
    """Time steps to the end time at the developed flow's stable step, shortened to land on sample times."""
    t = config.time
    dt = t.fixed_time_step or _developed_flow_limits(config).stable
    full = int(math.floor(t.end_time / t.sample_interval + 1e-9))
    rest = t.end_time - full * t.sample_interval
    per_interval = math.ceil(t.sample_interval / dt - 1e-9)
    return full * per_interval + (math.ceil(rest / dt - 1e-9) if rest > 1e-9 * t.end_time else 0)


def measured_rate(path: Path) -> Rate:
    """The rate from a benchmarks/throughput.py JSON file ({"results": [{"markers", "marker_evaluations_per_s"}]}),
    from its rows measured as campaigns step: at the default neighbour reach, with the steps launched
    (a run replays captured steps only when asked, solver.simulation), with the default kernel and C
    (a step costs the same whatever its length, so other C's rows repeat the sizes' rates); rows
    that timed a campaign's own batch (case campaign:FILE:SCALE) describe that campaign, not a size."""
    from solver.config import TimeConfig
    from solver.neighbours import DEFAULT_REACH

    data = json.loads(Path(path).read_text(encoding="utf-8"))
    rows = [r for r in data.get("results", [])  # as campaigns step: default reach, kernel and C, steps launched
            if r.get("reach", DEFAULT_REACH) == DEFAULT_REACH and not r.get("captured_steps", False)
            and r.get("kernel", "cubic_spline") == "cubic_spline" and not r.get("case", "").startswith("campaign:")
            and r.get("courant", TimeConfig.courant) == TimeConfig.courant]
    if not rows or not all("markers" in r and "marker_evaluations_per_s" in r for r in rows):
        raise ValueError(f"{path}: no results with markers and marker_evaluations_per_s")
    devices = ", ".join(sorted({r.get("device_name", "?") for r in rows}))
    points: dict[str, list[tuple[float, float]]] = {}
    for r in rows:  # benchmarks from before the Adams-Bashforth scheme name none: they ran the midpoint rule
        point = (float(r["markers"]), float(r["marker_evaluations_per_s"]))
        points.setdefault(r.get("integrator", "midpoint"), []).append(point)
    return _interpolated(points, f"measured: {path}", devices, ("size", "sizes"))


def _interpolated(points: dict[str, list[tuple[float, float]]], origin: str, detail: str,
                  what: tuple[str, str]) -> Rate:
    """A rate per scheme through its (markers, marker-evaluations per second) ``points``, log-log
    interpolated and held constant outside; its source reads "ORIGIN (DETAIL; [SCHEME: ]N WHAT (one, several),
    the span of markers[; ...]; how it is interpolated)", schemes named when there are several."""
    curves, parts = {}, []
    for scheme, measured in points.items():
        measured = sorted(measured)
        log_n, log_rate = np.log([p[0] for p in measured]), np.log([p[1] for p in measured])
        curves[scheme] = lambda n, x=log_n, y=log_rate: float(np.exp(np.interp(math.log(max(n, 1)), x, y)))
        span = f"{int(measured[0][0])}" if len(measured) == 1 else f"{int(measured[0][0])}..{int(measured[-1][0])}"
        counted = f"{len(measured)} {what[len(measured) != 1]}, {span} markers"
        parts.append(f"{scheme}: {counted}" if len(points) > 1 else counted)
    return Rate(source=f"{origin} ({detail}; {'; '.join(parts)}; log-log interpolation, held constant outside)",
                curves=curves)


def store_rate(directory: Path) -> Rate:
    """The rate at which the finished runs in the campaign store at ``directory`` ran: each batch's
    marker-evaluations over its wall time in status.json (set-up, stepping, sampling and
    checkpoints: the device time it took) against its total markers, on the device most of them
    ran on. For a campaign like one already run, this is a better guide than a benchmark, which
    times the bare step of a body-free pipe."""
    from solver import SimulationConfig, TimeConfig
    from solver.integrator import EVALUATIONS_PER_STEP

    from .store import Store

    store = Store(directory)
    if not store.manifest_path.exists():
        raise ValueError(f"{directory}: not a campaign store (no {store.manifest_path.name})")
    batches = Counter()
    for entry in store.manifest()["runs"]:
        status = store.status(entry["id"])
        if status.state != "done" or not store.has_result(entry["id"]) or not status.wall_time or not status.steps:
            continue
        attrs = store.result_attrs(entry["id"])
        if "batch_markers" in attrs:
            markers = float(attrs["batch_markers"])
            text = attrs.get("config_json")
            scheme = SimulationConfig.from_json(text).time.integrator if text else TimeConfig.integrator
            evaluations = EVALUATIONS_PER_STEP[scheme]
            batch = (status.device_name or status.device or "?", scheme, markers,
                     markers * evaluations * status.steps / status.wall_time)
            batches[batch] += 1
    if not batches:
        raise ValueError(f"{directory}: no finished runs with a measured rate")
    runs_on = Counter()
    for (device, *_), runs in batches.items():
        runs_on[device] += runs
    device, runs = runs_on.most_common(1)[0]
    points: dict[str, list[tuple[float, float]]] = {}
    for d, scheme, markers, rate in batches:
        if d == device:
            points.setdefault(scheme, []).append((markers, rate))
    ignored = sum(runs_on.values()) - runs
    detail = f"{device}; {runs} runs" + (f", {ignored} runs on other devices ignored" if ignored else "")
    return _interpolated(points, f"measured in campaign runs: {directory}", detail, ("batch", "batches"))


def _measured_then_mtime(path: Path) -> tuple[str, float]:
    try:
        measured = str(json.loads(path.read_text(encoding="utf-8")).get("measured", ""))
    except (ValueError, AttributeError):
        measured = ""
    return measured, path.stat().st_mtime


def find_rate(rate: float | None = None, benchmark: Path | None = None, directory: Path = BENCHMARK_DIR,
              store: Path | None = None) -> Rate:
    """An explicit ``rate``, else the rate of the finished runs in campaign ``store``, else
    ``benchmark``, else the newest throughput JSON in ``directory`` (by its "measured" date, files
    without one counting as older, then by modification time: a fresh clone gives every file the
    same time), else DEFAULT_RATE."""
    if rate is not None:
        return Rate(source="given with --rate", curves={None: lambda n: rate})
    if store is not None:
        return store_rate(store)
    if benchmark is not None:
        return measured_rate(benchmark)
    found = sorted(Path(directory).glob("*.json"), key=_measured_then_mtime) if Path(directory).is_dir() else []
    for path in reversed(found):
        try:
            return measured_rate(path)
        except (ValueError, KeyError, TypeError):
            continue
    return Rate(source=f"ASSUMED {DEFAULT_RATE:.3g} marker-evaluations/s (an H100; no benchmark JSON under "
                       f"{directory}/; measure one with benchmarks/throughput.py)", curves={None: lambda n: DEFAULT_RATE})


class MarkerCounts:
    """Exact marker counts, ``solver.geometry.build_markers(config).count``, each geometry counted once.

    The count depends on neither the seed nor the jitter, except where bodies cut the jittered
    fluid markers (a marker moved into a body is removed): then each config is counted itself.
    """

    def __init__(self):
        self.counted: dict[str, int] = {}

    def __call__(self, config) -> int:
        from solver.geometry import build_markers

        same = config if config.bodies and config.jitter > 0 else config.replace(seed=0, jitter=0.0)
        key = same.to_json(sort_keys=True)
        if key not in self.counted:
            self.counted[key] = build_markers(config).count
        return self.counted[key]


def estimate(runs, rate: Rate, batch_markers: int = 0) -> list[Cost]:
    """The cost of each run, at the rate of its batch's markers (batches of ``batch_markers``, as ``pinch run``
    packs them; 0 or 1: one run per batch)."""
    from solver.integrator import EVALUATIONS_PER_STEP

    from .batching import batches, run_queue

    count = MarkerCounts()
    batch_of = {}
    for index, batch in enumerate(batches(run_queue(batch_markers, count), runs)):
        total = sum(count(run.config) for run in batch)
        batch_of.update({run.id: (index, total) for run in batch})
    costs = []
    for run in runs:
        markers = count(run.config)
        n = steps(run.config)
        evaluations = float(markers) * EVALUATIONS_PER_STEP[run.config.time.integrator] * n
        index, total = batch_of[run.id]
        hours = evaluations / rate.at(total, run.config.time.integrator) / 3600.0
        costs.append(Cost(run.id, markers, n, evaluations, hours, index, total, step_limit(run.config)))
    return costs


def table(runs, costs: list[Cost], rate: Rate, batch_markers: int = 0) -> str:
    """The estimate as text: one line per run, the total, the rate used and the batches assumed."""
    lines = [f"{'run':<10} {'replica':>7} {'markers':>10} {'steps':>10} {'step set by':>11} {'marker-evals':>13} "
             f"{'GPU-h':>9}  parameters"]
    for run, c in zip(runs, costs):
        params = ", ".join(f"{k}={v}" for k, v in run.parameters.items())
        lines.append(f"{c.run_id:<10} {run.replica:>7} {c.markers:>10} {c.steps:>10} {c.limit:>11} {c.evaluations:>13.3g} "
                     f"{c.gpu_hours:>9.3g}  {params}")
    total_evals = sum(c.evaluations for c in costs)
    total_hours = sum(c.gpu_hours for c in costs)
    lines.append(f"{'total':<10} {len(costs):>7} {'':>10} {sum(c.steps for c in costs):>10} {'':>11} {total_evals:>13.3g} "
                 f"{total_hours:>9.3g}")
    lines.append(f"rate: {rate.source}")
    if batch_markers <= 1:
        lines.append(f"batches: one run per batch (--batch-markers {batch_markers}); the rate at each run's markers")
    else:
        sizes = Counter(c.batch for c in costs).values()
        runs_each = f"{min(sizes)}" if min(sizes) == max(sizes) else f"{min(sizes)} to {max(sizes)}"
        lines.append(f"batches: up to {batch_markers} markers (--batch-markers {batch_markers}): {len(sizes)} "
                     f"of {runs_each} runs; the rate at each batch's total markers")
    lines += unmeasured_schemes(runs, rate)
    return "\n".join(lines)


def unmeasured_schemes(runs, rate: Rate) -> list[str]:
    """A line for each integration scheme of ``runs`` that ``rate`` has no measurement of: which
    scheme's rate stands in, and whether the hours shown are then a lower or an upper bound."""
    from solver.integrator import EVALUATIONS_PER_STEP

    lines = []
    for scheme, count in Counter(run.config.time.integrator for run in runs).items():
        if rate.measured_with(scheme):
            continue
        other = rate.stand_in(scheme)
        fewer = EVALUATIONS_PER_STEP[scheme] < EVALUATIONS_PER_STEP[other]
        lines.append(f"note: {count} runs step by {scheme}, which the rate was not measured with: they are costed at "
                     f"the {other} rate per marker-evaluation, and a step's binning, sort and integration are shared "
                     f"by {'fewer' if fewer else 'more'} evaluations, so their GPU-hours are "
                     f"{'a lower' if fewer else 'an upper'} bound (measure: benchmarks/throughput.py --integrator {scheme})")
    return lines
