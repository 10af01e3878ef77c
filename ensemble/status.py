"""`pinch status`: the state of each run of a campaign, totals per state, and the errors of failures."""

from __future__ import annotations

import json
from collections import Counter
from datetime import datetime, timezone

from .store import STATES, Store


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
            failures.append(f"{entry['id']} ({s.state}, {s.attempts} attempts): {s.error}")
    lines.append("totals: " + ", ".join(f"{counts[state]} {state}" for state in STATES))
    lines.extend(checkpoint_lines(store))
    if failures:
        lines.append("errors:")
        lines.extend(f"  {line}" for line in failures)
    return "\n".join(lines)


def checkpoint_lines(store: Store) -> list[str]:
    """One line per checkpoint in the store: how far its batch had come when it was written."""
    paths = sorted((store.directory / "checkpoints").glob("batch-*.npz"))
    if not paths:
        return []
    from solver.checkpoint import read_meta

    lines = ["checkpoints (batches in progress, resumed by the next pinch run):"]
    for path in paths:
        meta = read_meta(path)
        end = json.loads(meta["configs"][0])["time"]["end_time"]
        written = datetime.fromtimestamp(path.stat().st_mtime, timezone.utc).isoformat(timespec="seconds")
        failed = sum(f is not None for f in meta["failures"])
        lines.append(f"  {path.name}: {len(meta['configs'])} runs ({failed} failed) at t = {meta['time']:.4g} of "
                     f"{end:.4g} s, step {meta['step']}, {meta['wall_time']:.0f} s of stepping; written {written}")
    return lines
