"""Marker-evaluations per second of the full solver step, for periodic pipes of growing size.

A marker-evaluation is one marker's share of one rate (force) evaluation; a midpoint RK2 step
holds two, and the rate counts the whole step: neighbour binning and sort, density
re-initialisation, boundary extrapolation, XSPH, continuity and momentum, integration and the
periodic health checks. Each case runs in a fresh process so its GPU memory high-water mark is
its own. Prints a table and writes JSON.

    python benchmarks/throughput.py --device cuda:0 --out results.json
    python benchmarks/throughput.py --device cpu --sizes 2e4 --steps 5      # a smoke run here
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time


def pipe_config(target_markers: float):
    """A periodic pipe of about ``target_markers`` markers: the paper's Table 3 fluid at Re = 60,
    24 to 60 markers across the radius, length chosen to reach the target."""
    from solver import FluidConfig, PipeDomain, SimulationConfig, TimeConfig, body_force_for_reynolds

    fluid = FluidConfig(density=1180.0, viscosity=0.05)
    n_radius = max(10, min(60, round((target_markers / 60) ** (1 / 3) * 1.1)))
    radius = 5.6e-3
    dx = radius / n_radius
    per_slice = math.pi * n_radius**2 + 2 * math.pi * (n_radius + 1.5) * 3
    slices = max(9, round(target_markers / per_slice))
    domain = PipeDomain(radius=radius, length=slices * dx)
    return SimulationConfig(
        domain=domain, fluid=fluid, spacing=dx, body_force=body_force_for_reynolds(domain, fluid, 60.0),
        time=TimeConfig(end_time=1.0, sample_interval=1.0),
    )


def run_case(size: float, steps: int, device: str, reach: int) -> dict:
    import warp as wp

    from solver import Simulation
    from solver.integrator import EVALUATIONS_PER_STEP

    config = pipe_config(size)
    wp.init()
    cuda = wp.get_device(device).is_cuda
    before = wp.get_mempool_used_mem_current(device) if cuda else 0
    sim = Simulation(config, device=device, neighbour_reach=reach)
    for _ in range(config.time.control_interval):  # compile, warm up, first health check
        sim.step()
    wp.synchronize_device(device)
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wp.synchronize_device(device)
    wall = time.perf_counter() - start
    peak = wp.get_mempool_used_mem_high(device) - before if cuda else None
    n = sim.marker_count
    return {
        "markers": n, "fluid_markers": sim.fluid_count, "reach": reach, "steps": steps,
        "wall_s": wall, "ms_per_step": 1e3 * wall / steps,
        "marker_evaluations_per_s": n * EVALUATIONS_PER_STEP * steps / wall,
        "gpu_bytes_per_marker": peak / n if peak is not None else None,
        "device": device, "device_name": wp.get_device(device).name,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--sizes", default="1e5,1e6,4e6", help="comma-separated target marker counts")
    parser.add_argument("--reach", default="1,2", help="comma-separated neighbour reaches to compare")
    parser.add_argument("--steps", type=int, default=0, help="timed steps per case (default: about 2e8 marker-steps)")
    parser.add_argument("--out", default=None, help="JSON file for the results")
    parser.add_argument("--case", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.case:  # child process: one case, JSON on the last line of stdout
        size, reach, steps = args.case.split(":")
        print(json.dumps(run_case(float(size), int(steps), args.device, int(reach))))
        return 0

    results = []
    for size in (float(s) for s in args.sizes.split(",")):
        steps = args.steps or max(10, min(500, round(2e8 / size)))
        for reach in (int(r) for r in args.reach.split(",")):
            cmd = [sys.executable, __file__, "--device", args.device, "--case", f"{size}:{reach}:{steps}"]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                print(done.stderr[-2000:], file=sys.stderr)
                return done.returncode
            results.append(json.loads(done.stdout.strip().splitlines()[-1]))
            r = results[-1]
            mem = f"{r['gpu_bytes_per_marker']:.0f}" if r["gpu_bytes_per_marker"] is not None else "-"
            print(f"{r['markers']:>9} markers  reach {reach}  {r['ms_per_step']:8.2f} ms/step  "
                  f"{r['marker_evaluations_per_s']:.3e} marker-evaluations/s  {mem} B/marker  {r['device_name']}",
                  flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"benchmark": "throughput", "case": "periodic pipe, Table 3 fluid, Re = 60", "results": results}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
