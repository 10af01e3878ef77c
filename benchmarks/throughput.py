"""Marker-evaluations per second of the full solver step: large runs, a batch of small replicas,
and the Segre-Silberberg channel of the paper's Table 3.

A marker-evaluation is one marker's share of one rate (force) evaluation; a midpoint RK2 step
holds two (an Adams-Bashforth step, ``--integrator adams_bashforth3``, one), and the rate counts the whole step: neighbour binning and sort, density
re-initialisation, boundary extrapolation, XSPH, continuity and momentum, bodies, integration and
the periodic health checks. Cases:

- ``pipe:N``: one periodic pipe of about N markers (Table 3 fluid, Re = 60), no bodies; the
  largest also gets a breakdown of the step by phase;
- ``batch:RxN``: R replicas of the ``pipe:N`` run in one BatchedSimulation;
- ``campaign:FILE:SCALE``: every run of a campaign at a scale in one batch (they must share a
  batch, as the executor would pack them), with the campaign's own scheme, kernel and C: how fast a
  campaign steps, bodies and all, against the pipes without bodies;
- ``segre_silberberg``: Table 3's pipe (R = 5.6 mm, a = 0.4 mm, Re = 60, 3 markers per sphere
  radius) with 8 free spheres at 0.1 % volume fraction (periodic length 21.8 mm), reported also as
  simulated seconds per GPU-hour and the GPU-hours of the paper's ensemble of 192 runs of 14 s.

Each case runs in a fresh process so that its GPU memory high-water mark is its own. Prints a
table and writes JSON.

    python benchmarks/throughput.py --device cuda:0 --out results.json
    python benchmarks/throughput.py --device cpu --cases pipe:2e4,batch:2x1e4 --steps 5   # a smoke run here
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import subprocess
import sys
import time
from datetime import datetime, timezone

DEFAULT_CASES = "pipe:3e4,pipe:1e6,pipe:4e6,batch:64x3e4,segre_silberberg"
#: The paper's Segre-Silberberg ensemble (section 3.4): runs and simulated time of each [s].
PAPER_RUNS, PAPER_END_TIME = 192, 14.0


def pipe_config(target_markers: float):
    """A periodic pipe of about ``target_markers`` markers: the paper's Table 3 fluid at Re = 60,
    10 to 60 markers across the radius, length chosen to reach the target."""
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
        initial_velocity="steady", time=TimeConfig(end_time=1.0, sample_interval=1.0),
    )


def segre_silberberg_config(spheres: int = 8, volume_fraction: float = 1e-3, seed: int = 1):
    """Table 3's pipe with ``spheres`` free neutrally buoyant spheres at random, non-overlapping,
    at least a radius off the wall; the periodic length holds them at ``volume_fraction``."""
    import numpy as np

    from solver import BodyConfig, FluidConfig, PipeDomain, SimulationConfig, TimeConfig, body_force_for_reynolds

    radius, a = 5.6e-3, 0.4e-3
    dx = a / 3
    fluid = FluidConfig(density=1180.0, viscosity=0.05)
    length = spheres * (4 / 3) * math.pi * a**3 / (volume_fraction * math.pi * radius**2)
    length = round(length / dx) * dx
    domain = PipeDomain(radius=radius, length=length)
    rng = np.random.default_rng(seed)
    centres: list[np.ndarray] = []
    while len(centres) < spheres:
        r, theta = radius * math.sqrt(rng.uniform(0, 0.8)), rng.uniform(0, 2 * math.pi)
        c = np.array([rng.uniform(0, length), r * math.cos(theta), r * math.sin(theta)])
        gaps = [np.linalg.norm(np.r_[(c[0] - o[0] + length / 2) % length - length / 2, c[1:] - o[1:]]) for o in centres]
        if all(g > 3 * a for g in gaps):
            centres.append(c)
    return SimulationConfig(
        domain=domain, fluid=fluid, spacing=dx, body_force=body_force_for_reynolds(domain, fluid, 60.0),
        initial_velocity="steady", time=TimeConfig(end_time=PAPER_END_TIME, sample_interval=0.1),
        bodies=tuple(BodyConfig.sphere(a, tuple(float(v) for v in c)) for c in centres),
    )


def configs_of(case: str) -> list:
    kind, _, arg = case.partition(":")
    if kind == "pipe":
        return [pipe_config(float(arg))]
    if kind == "batch":
        replicas, size = arg.split("x")
        return [pipe_config(float(size))] * int(replicas)
    if kind == "segre_silberberg":
        return [segre_silberberg_config()]
    if kind == "campaign":
        from ensemble.expand import expand
        from ensemble.schema import load_campaign

        file, _, scale = arg.rpartition(":")
        return [run.config for run in expand(load_campaign(file, scale))]
    raise ValueError(f"unknown case {case!r}: pipe:N, batch:RxN or segre_silberberg")


def _timed(device, repeats: int, action) -> float:
    """Mean wall time of ``action`` over ``repeats`` calls [ms], the device synchronised."""
    import warp as wp

    wp.synchronize_device(device)
    start = time.perf_counter()
    for _ in range(repeats):
        action()
    wp.synchronize_device(device)
    return 1e3 * (time.perf_counter() - start) / repeats


def phases(sim, repeats: int = 20) -> dict:
    """The step's parts, each timed alone [ms]: once per step (sort, density re-initialisation
    amortised over its interval) or per stage (two of them a step)."""
    integ, dev = sim.integrator, sim.device
    dt = sim.dt
    out = {
        "sort (per step)": _timed(dev, repeats, integ.sort),
        "boundary extrapolation (per stage)": _timed(dev, repeats, integ._boundary_conditions),
        "rates: boundary + XSPH + continuity/momentum (per stage)": _timed(dev, repeats, integ.evaluate_rates),
        "density re-initialisation (per step, amortised)":
            _timed(dev, repeats, integ.reinitialise_density) / sim.config.time.density_reinit_interval,
        "health check (per step, amortised)": _timed(dev, repeats, sim.check_health) / sim.config.time.control_interval,
    }
    if hasattr(integ, "advance_stage"):
        out["advance (per stage)"] = _timed(dev, repeats, lambda: integ.advance_stage(0.0, last_stage=False))
    if sim.bodies:
        out["body loads (per stage)"] = _timed(dev, repeats, lambda: sim.bodies.compute_loads(
            sim.markers, sim.cells.grid, integ.params))
    sim.dt = dt
    return out


def run_case(case: str, steps: int, device: str, reach: int | None = None, capture: bool = False,
             integrator: str = "midpoint", kernel: str = "cubic_spline", courant: float | None = None) -> dict:
    """Times ``steps`` steps of ``case``; reach: neighbour cells per search radius (default the
    solver's); capture: steps replayed from captured CUDA graphs; integrator: the time
    integration scheme (solver.integrator); kernel: the SPH kernel (FluidConfig.kernel); courant:
    the acoustic safety factor C of the time step (TimeConfig.courant; None: the config's own). A
    step costs the same whatever its length, so C changes the simulated seconds per GPU-hour, not
    the marker-evaluations per second."""
    import warp as wp

    from solver import BatchedSimulation
    from solver.integrator import EVALUATIONS_PER_STEP
    from solver.neighbours import DEFAULT_REACH

    configs = configs_of(case)
    if not case.startswith("campaign:"):
        time_options = {"integrator": integrator} | ({"courant": courant} if courant is not None else {})
        configs = [c.replace(time=dataclasses.replace(c.time, **time_options),
                             fluid=dataclasses.replace(c.fluid, kernel=kernel)) for c in configs]
    wp.init()
    cuda = wp.get_device(device).is_cuda
    before = wp.get_mempool_used_mem_current(device) if cuda else 0
    sim = BatchedSimulation(configs, device=device, neighbour_reach=reach or DEFAULT_REACH, capture_steps=capture)
    for _ in range(sim.config.time.control_interval):  # compile, warm up, first health check
        sim.step()
    wp.synchronize_device(device)
    start = time.perf_counter()
    t0 = sim.time
    for _ in range(steps):
        sim.step()
    wp.synchronize_device(device)
    wall = time.perf_counter() - start
    peak = wp.get_mempool_used_mem_high(device) - before if cuda else None
    n = sim.marker_count
    result = {
        "case": case, "markers": n, "replicas": sim.replica_count, "markers_per_replica": n // sim.replica_count,
        "bodies": sim.bodies.count if sim.bodies else 0, "steps": steps, "wall_s": wall,
        "ms_per_step": 1e3 * wall / steps,
        "marker_evaluations_per_s": n * EVALUATIONS_PER_STEP[sim.config.time.integrator] * steps / wall,
        "gpu_bytes_per_marker": peak / n if peak is not None else None, "time_step_s": (sim.time - t0) / steps,
        "device": device, "device_name": wp.get_device(device).name, "warp_version": wp.__version__,
        "reach": sim.cells.grid.reach, "captured_steps": sim.integrator.capture,
        "integrator": sim.config.time.integrator, "kernel": sim.config.fluid.kernel,
        "courant": sim.config.time.courant,
    }
    if case == "segre_silberberg":
        per_hour = (sim.time - t0) / wall * 3600.0
        result.update(simulated_seconds_per_gpu_hour=per_hour,
                      paper_ensemble_gpu_hours=PAPER_RUNS * PAPER_END_TIME / per_hour,
                      spacing_m=sim.config.spacing, length_m=sim.config.domain.length)
    if case == "pipe:1e6":
        result["phases_ms"] = phases(sim)
    return result


def _line(r: dict) -> str:
    mem = f"{r['gpu_bytes_per_marker']:.0f}" if r["gpu_bytes_per_marker"] is not None else "-"
    text = (f"{r['case']:<18} {r['markers']:>9} markers {r['replicas']:>3} repl  {r['ms_per_step']:8.2f} ms/step  "
            f"{r['marker_evaluations_per_s']:.3e} marker-evals/s  {mem:>4} B/marker  {r['device_name']}  "
            f"reach {r.get('reach', '?')}  {r.get('integrator', 'midpoint')}  {r.get('kernel', 'cubic_spline')}  "
            f"C {r.get('courant', '?')}"
            f"{'  captured' if r.get('captured_steps') else ''}")
    if "simulated_seconds_per_gpu_hour" in r:
        text += (f"\n{'':<18} {r['simulated_seconds_per_gpu_hour']:.3g} simulated s per GPU-hour; "
                 f"{PAPER_RUNS} runs of {PAPER_END_TIME:g} s: {r['paper_ensemble_gpu_hours']:.0f} GPU-hours")
    for name, ms in r.get("phases_ms", {}).items():
        text += f"\n{'':<18}   {ms:8.3f} ms  {name}"
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--cases", default=DEFAULT_CASES, help=f"comma-separated cases (default {DEFAULT_CASES})")
    parser.add_argument("--steps", type=int, default=0, help="timed steps per case (default: about 2e8 marker-steps)")
    parser.add_argument("--out", default=None, help="JSON file for the results")
    parser.add_argument("--reach", type=int, default=None, help="neighbour cells per search radius (default: the solver's)")
    parser.add_argument("--capture", action="store_true", help="replay steps from captured CUDA graphs")
    parser.add_argument("--integrator", default="midpoint",
                        help="time integration scheme(s), comma-separated: every case runs with each (solver.integrator)")
    parser.add_argument("--kernel", default="cubic_spline",
                        help="SPH kernel(s), comma-separated: every case runs with each (FluidConfig.kernel)")
    parser.add_argument("--courant", default=None,
                        help="acoustic safety factor(s) C, comma-separated: every case runs with each "
                             "(default: the config's own, TimeConfig.courant)")
    parser.add_argument("--case", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.case:  # child process: one case, JSON on the last line of stdout
        case, steps = args.case.rsplit("@", 1)
        courant = float(args.courant) if args.courant else None
        print(json.dumps(run_case(case, int(steps), args.device, args.reach, args.capture, args.integrator,
                                  args.kernel, courant)))
        return 0

    results = []
    courants = args.courant.split(",") if args.courant else [None]
    variants = list(itertools.product(args.integrator.split(","), args.kernel.split(","), courants))
    for integrator, kernel, courant in variants:
        for case in args.cases.split(","):
            if case.startswith("campaign:"):
                if (integrator, kernel, courant) != variants[0]:
                    continue  # its own scheme, kernel and C: once
                steps = args.steps or 200
            else:
                size = float(case.partition(":")[2].split("x")[-1]) if ":" in case else 9e5
                steps = args.steps or max(10, min(500, round(2e8 / (size * len(configs_of(case))))))
            cmd = [sys.executable, __file__, "--device", args.device, "--case", f"{case}@{steps}"]
            cmd += ["--reach", str(args.reach)] if args.reach else []
            cmd += ["--capture"] if args.capture else []
            cmd += ["--integrator", integrator, "--kernel", kernel]
            cmd += ["--courant", courant] if courant else []
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                print(done.stderr[-3000:], file=sys.stderr)
                return done.returncode
            results.append(json.loads(done.stdout.strip().splitlines()[-1]))
            print(_line(results[-1]), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            measured = datetime.now(timezone.utc).isoformat(timespec="seconds")
            json.dump({"benchmark": "throughput", "measured": measured, "cases": args.cases, "results": results}, f,
                      indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
