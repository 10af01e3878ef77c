"""`pinch status`: the state of each run of a campaign, totals per state, and the errors of failures."""

from __future__ import annotations

import json
from collections import Counter
from datetime import datetime, timezone

import numpy as np

from .progress import clock
from .store import STATES, Store, config_key


def _number(value, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def status_table(store: Store, runs: list[dict]) -> str:
    """The table for ``runs`` (manifest entries) as stored in ``store``."""
    lines = [f"{store.directory}: {len(runs)} runs",
             f"{'run':<10} {'replica':>7} {'state':<8} {'tries':>5} {'wall [s]':>9} {'t [s]':>9} {'steps':>8} "
             f"{'device':<24} parameters"]
    counts: Counter = Counter()
    failures = []
    for entry in runs:
        s = store.status(entry["id"])
        counts[s.state] += 1
        params = ", ".join(f"{k}={v}" for k, v in entry.get("parameters", {}).items())
        device = s.device_name or s.device or "-"
        lines.append(f"{entry['id']:<10} {entry['replica']:>7} {s.state:<8} {s.attempts:>5} {_number(s.wall_time, '9.1f')} "
                     f"{_number(s.simulated_time, '9.4g')} {_number(s.steps, '8d')} {device[:24]:<24} {params}")
        if s.error and s.state != "done":
            kept = store.diverged_path(entry["id"])
            samples = f"; its samples up to then: {kept}" if kept.exists() else ""
            failures.append(f"{entry['id']} ({s.state}, {s.attempts} attempts): {s.error}{samples}")
    lines.append("totals: " + ", ".join(f"{counts[state]} {state}" for state in STATES))
    lines.extend(checkpoint_lines(store, runs))
    lines.extend(final_state_lines(store))
    if failures:
        lines.append("errors:")
        lines.extend(f"  {line}" for line in failures)
    return "\n".join(lines)


def checkpoint_lines(store: Store, runs: list[dict]) -> list[str]:
    """For each checkpoint in the store, how far its batch had come when it was written, and below
    it each run with bodies: t* and its bodies' lateral positions at the start and now."""
    paths = sorted((store.directory / "checkpoints").glob("batch-*.npz"))
    if not paths:
        return []
    from solver.checkpoint import read_meta
    from solver.simulation import checkpoint_progress

    lines = ["checkpoints (batches in progress, resumed by the next pinch run; their trajectories so far: "
             "pinch report --in-progress):"]
    run_ids = store.run_ids_by_config(runs)
    for path in paths:
        meta = read_meta(path)
        end = json.loads(meta["configs"][0])["time"]["end_time"]
        written = datetime.fromtimestamp(path.stat().st_mtime, timezone.utc).isoformat(timespec="seconds")
        failed = sum(f is not None for f in meta["failures"])
        left = stepping_left(meta["time"], end, meta["wall_time"])
        more = "" if left is None else f" (about {clock(left)} more at that rate)"
        lines.append(f"  {path.name}: {len(meta['configs'])} runs ({failed} failed) at t = {meta['time']:.4g} of "
                     f"{end:.4g} s, step {meta['step']}, {meta['wall_time']:.0f} s of stepping{more}; written {written}")
        for progress in checkpoint_progress(path):
            line = progress_line(progress)
            if line:
                lines.append(f"    {run_ids.get(config_key(progress.config.to_json()), '(not in manifest)'):<10} {line}")
    return lines


def final_state_lines(store: Store) -> list[str]:
    """The kept final states (pinch run --keep-final-state): how many runs each holds and how far they
    ran; the same runs given a later end time go on from them."""
    paths = sorted((store.directory / "final").glob("batch-*.npz"))
    if not paths:
        return []
    from solver.checkpoint import read_meta

    lines = ["kept final states (the same runs given a later end time go on from them):"]
    for path in paths:
        meta = read_meta(path)
        failed = sum(f is not None for f in meta["failures"])
        lines.append(f"  {path.name}: {len(meta['configs'])} runs ({failed} failed) at t = {meta['time']:.4g} s, "
                     f"step {meta['step']}, {meta['wall_time']:.0f} s of stepping")
    return lines


def stepping_left(time: float, end_time: float, wall_time: float) -> float | None:
    """Wall seconds [s] a batch at simulated ``time`` [s] after ``wall_time`` [s] of stepping still
    needs to reach ``end_time`` [s] at its rate so far; None before it has stepped. Its steps cost
    the same whatever their length, and the acoustic limit that sets the length of these runs'
    steps barely changes, so the rate so far is the rate to come."""
    if time <= 0.0 or wall_time <= 0.0:
        return None
    return wall_time * max(end_time - time, 0.0) / time


#: Bodies of a run listed one by one in a progress line; more are summarised by their median.
LISTED_BODIES = 3


def progress_line(progress) -> str:
    """"t* T, r/R A -> B" for a run of a checkpointed batch (solver.ReplicaProgress), with
    ", flow F V" where it sampled its bulk velocity (F: over the laminar mean velocity V); "" for
    one without bodies, or without a mean flow to measure t* by."""
    from solver.dimensionless import convective_time
    from solver.observe import LATERAL_LABELS, lateral_variable

    if progress.failure is not None:
        return f"failed at t = {progress.failure.time:.4g} s: {progress.failure.cause}"
    if progress.lateral is None or len(progress.times) == 0:
        return ""
    config = progress.config
    try:
        t_star = progress.times[-1] / convective_time(config.domain, config.fluid, config.body_force)
    except ValueError:
        return ""
    label = LATERAL_LABELS[lateral_variable(config)]
    first, last = progress.lateral[0], progress.lateral[-1]
    flow = ""
    if progress.flow_rate is not None and np.isfinite(progress.flow_rate[-1]):
        flow = f", flow {progress.flow_rate[-1]:.3f} V"
    if len(first) <= LISTED_BODIES:
        moves = ", ".join(f"{a:.3f} -> {b:.3f}" for a, b in zip(first, last))
        return f"t* {t_star:.3g}, {label} {moves}{flow}"
    return (f"t* {t_star:.3g}, {len(first)} bodies, median {label} {np.median(first):.3f} -> "
            f"{np.median(last):.3f}{flow}")
