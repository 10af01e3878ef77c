"""GPU time of every kernel, copy and memset in the solver's step, from CUDA events (Warp's
activity timing, ``wp.timing_begin``): the breakdown a profiler would give, on a host without one.

For each case (benchmarks/throughput.py's names), a few warm-up steps, then ``--steps`` steps
recorded; each activity is reported as calls and GPU milliseconds per step and its share of the
recorded GPU time, beside the wall time of the same steps stepped without recording (recording
adds a little per launch). The steps are launched, not replayed from captured graphs
(solver.integrator), since the recording times each launch. Prints a table per case and writes JSON.

    python benchmarks/kernel_profile.py --device cuda:0 --cases pipe:1e6,segre_silberberg --out profile.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput  # noqa: E402


def activity_table(activities, steps: int) -> list[dict]:
    """Recorded activities (objects with ``name`` and ``elapsed`` [ms]) summed by name over
    ``steps`` steps: calls and milliseconds per step and share of the total, largest first."""
    calls: dict[str, int] = defaultdict(int)
    elapsed: dict[str, float] = defaultdict(float)
    for a in activities:
        calls[a.name] += 1
        elapsed[a.name] += a.elapsed
    total = sum(elapsed.values())
    rows = [{"activity": name, "calls_per_step": calls[name] / steps, "ms_per_step": elapsed[name] / steps,
             "share": elapsed[name] / total if total > 0 else 0.0} for name in elapsed]
    return sorted(rows, key=lambda r: r["ms_per_step"], reverse=True)


def profile_case(case: str, steps: int, device: str) -> dict:
    """Steps ``case`` ``steps`` times unrecorded (wall time), then ``steps`` times recorded."""
    import warp as wp

    from solver import BatchedSimulation

    wp.init()
    sim = BatchedSimulation(throughput.configs_of(case), device=device, capture_steps=False)
    for _ in range(sim.config.time.control_interval):  # compile, warm up, first health check
        sim.step()
    wp.synchronize_device(device)
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wp.synchronize_device(device)
    wall_ms = 1e3 * (time.perf_counter() - start) / steps
    wp.timing_begin(cuda_filter=wp.TIMING_ALL)
    for _ in range(steps):
        sim.step()
    rows = activity_table(wp.timing_end(), steps)
    return {"case": case, "markers": sim.marker_count, "steps": steps, "wall_ms_per_step": wall_ms,
            "recorded_gpu_ms_per_step": sum(r["ms_per_step"] for r in rows), "activities": rows,
            "device_name": wp.get_device(device).name, "warp_version": wp.__version__}


def _print(result: dict, top: int) -> None:
    print(f"{result['case']}: {result['markers']} markers, {result['wall_ms_per_step']:.3f} ms per step (wall), "
          f"{result['recorded_gpu_ms_per_step']:.3f} ms of recorded GPU activity, {result['device_name']}")
    for r in result["activities"][:top]:
        print(f"  {r['ms_per_step']:8.3f} ms  {100 * r['share']:5.1f}%  {r['calls_per_step']:5.1f}x  {r['activity']}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--cases", default="pipe:1e6,segre_silberberg")
    parser.add_argument("--steps", type=int, default=20, help="steps timed and recorded per case")
    parser.add_argument("--top", type=int, default=25, help="activities printed per case")
    parser.add_argument("--out", default=None, help="JSON file for the results")
    args = parser.parse_args(argv)
    import warp as wp

    if not wp.get_device(args.device).is_cuda:
        print(f"{args.device}: activity timing records CUDA work only", file=sys.stderr)
        return 2
    results = []
    for case in args.cases.split(","):
        results.append(profile_case(case, args.steps, args.device))
        _print(results[-1], args.top)
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"benchmark": "kernel_profile", "measured": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                       "results": results}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
