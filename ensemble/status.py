"""`pinch status`: the state of each run of a campaign, totals per state, and the errors of failures."""

from __future__ import annotations

from collections import Counter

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
    if failures:
        lines.append("errors:")
        lines.extend(f"  {line}" for line in failures)
    return "\n".join(lines)
