"""Migration validation runs for the GPU machine: one body per run, its trajectory written as JSON.

cylinder: paper section 3.2, Table 2: a neutrally buoyant circular cylinder in plane Poiseuille
    flow (the Table 1 channel, w = 2 mm, water), a/w = 0.125, Re_c = rho V_mean a / mu = 12.73,
    released at y/w = --release. References: y_eq/w = 0.2745 (Inamuro et al. 2000), 0.2732 and the
    trajectory from 0.4 (Pan & Glowinski 2002), 0.2785 / 0.7215 (the paper's LL result).
sphere: paper section 3.3, Fig. 5 (and 4.1 with --motion no_rotation): a neutrally buoyant sphere
    in pipe flow, Table 3 fluid (R = 5.6 mm, rho = 1180, mu = 0.05), Re = rho V_mean 2R / mu = 60,
    a/R = 0.1, released at r/R = --release. Reference: r_eq/R = 0.6 (Segre & Silberberg).

Each run stops at --travel (in w or R) or at --deadline seconds of wall time, whichever comes
first, so that a run that cannot finish in a GPU call still reports its trajectory so far.

    python benchmarks/validate_migration.py cylinder --release 0.4 --device cuda:0 --out cyl.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np


def cylinder_config(release: float, markers_across: int, length_in_widths: float):
    from solver import BodyConfig, ChannelDomain, FluidConfig, SimulationConfig, TimeConfig
    from solver.validation import TABLE1, minimal_periodic_extent

    width = TABLE1["width"]
    a = 0.125 * width
    fluid = FluidConfig(density=TABLE1["density"], viscosity=TABLE1["viscosity"])
    v_mean = 12.73 * fluid.kinematic_viscosity / a
    dx = width / markers_across
    length = round(length_in_widths * markers_across) * dx
    config = SimulationConfig(
        domain=ChannelDomain(width=width, length=length, depth=minimal_periodic_extent(dx, 1.4)),
        fluid=fluid, spacing=dx, body_force=(12 * fluid.kinematic_viscosity * v_mean / width**2, 0.0, 0.0),
        initial_velocity="steady", time=TimeConfig(end_time=1.0, sample_interval=1.0),
        bodies=(BodyConfig.cylinder(a, (length / 2, release * width, 0.0)),),
    )
    return config, width, v_mean


def sphere_config(release: float, markers_per_radius: int, length_in_radii: float, motion: str):
    from solver import BodyConfig, FluidConfig, PipeDomain, SimulationConfig, TimeConfig, body_force_for_reynolds

    radius = 5.6e-3
    a = 0.1 * radius
    dx = a / markers_per_radius
    fluid = FluidConfig(density=1180.0, viscosity=0.05)
    length = round(length_in_radii * markers_per_radius) * dx
    domain = PipeDomain(radius=radius, length=length)
    force = body_force_for_reynolds(domain, fluid, 60.0)
    v_mean = force[0] * radius**2 / (8 * fluid.kinematic_viscosity)
    config = SimulationConfig(
        domain=domain, fluid=fluid, spacing=dx, body_force=force, initial_velocity="steady",
        time=TimeConfig(end_time=1.0, sample_interval=1.0),
        bodies=(BodyConfig.sphere(a, (length / 2, release * radius, 0.0), motion=motion),),
    )
    return config, radius, v_mean


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=["cylinder", "sphere"])
    parser.add_argument("--release", type=float, required=True, help="initial y/w (cylinder) or r/R (sphere)")
    parser.add_argument("--motion", default="free", choices=["free", "no_rotation"])
    parser.add_argument("--resolution", type=int, default=None,
                        help="markers across the channel (cylinder, default 48) or per sphere radius (default 3)")
    parser.add_argument("--length", type=float, default=None,
                        help="periodic length in channel widths (cylinder, default 4) or sphere radii (default 20)")
    parser.add_argument("--travel", type=float, default=None, help="stop after this axial travel in w or R")
    parser.add_argument("--deadline", type=float, default=480.0, help="stop after this many wall seconds")
    parser.add_argument("--samples", type=int, default=400, help="trajectory samples over the planned travel")
    parser.add_argument("--device", default=None)
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)

    from solver import Simulation

    if args.case == "cylinder":
        config, scale, v_mean = cylinder_config(args.release, args.resolution or 48, args.length or 4.0)
        lateral_name, reference = "y/w", {"Inamuro 2000": 0.2745, "Pan & Glowinski 2002": 0.2732, "paper LL": 0.2785}
        travel_goal = args.travel or 25.0
    else:
        config, scale, v_mean = sphere_config(args.release, args.resolution or 3, args.length or 20.0, args.motion)
        lateral_name, reference = "r/R", {"Segre & Silberberg 1962": 0.6}
        travel_goal = args.travel or 230.0

    start = time.perf_counter()
    sim = Simulation(config, device=args.device)
    setup = time.perf_counter() - start
    every = max(1, int(travel_goal * scale / (v_mean * sim.dt) / args.samples))
    rows = []

    def record():
        b = sim.bodies.sample()
        x = b["position"][0]
        lateral = x[1] / scale if args.case == "cylinder" else math.hypot(x[1], x[2]) / scale
        rows.append({"step": sim.step_count, "time": sim.time, "t_star": sim.time * v_mean / scale,
                     "travel": float(b["travel"][0] / scale), "lateral": lateral,
                     "lateral_velocity_over_V": float(b["velocity"][0, 1] / v_mean),
                     "axial_velocity_over_V": float(b["velocity"][0, 0] / v_mean),
                     "spin": float(b["angular_velocity"][0, 2])})

    record()
    stop_reason = "travel reached"
    run_start = time.perf_counter()
    while rows[-1]["travel"] < travel_goal:
        for _ in range(every):
            sim.step()
        record()
        if time.perf_counter() - start > args.deadline:
            stop_reason = "deadline"
            break
    wall = time.perf_counter() - run_start
    tail = [r["lateral"] for r in rows[int(0.8 * len(rows)):]]
    summary = {
        "case": args.case, "release": args.release, "motion": args.motion, "lateral": lateral_name,
        "markers": sim.marker_count, "spacing": config.spacing, "body_radius_in_spacings": config.bodies[0].radii[0] / config.spacing,
        "steps": sim.step_count, "simulated_time": sim.time, "wall_s": wall, "setup_s": setup,
        "steps_per_s": sim.step_count / wall, "travel": rows[-1]["travel"], "travel_goal": travel_goal,
        "stop": stop_reason, "final_lateral": rows[-1]["lateral"],
        "late_mean_lateral": float(np.mean(tail)), "late_std_lateral": float(np.std(tail)),
        "reference": reference, "device": sim.device, "config_json": config.to_json(),
    }
    with open(args.out, "w") as f:
        json.dump({"summary": summary, "trajectory": rows}, f)
    print(f"{args.case} {args.motion} release {args.release}: travel {rows[-1]['travel']:.2f} (goal {travel_goal}), "
          f"{lateral_name} {args.release} -> {rows[-1]['lateral']:.4f} (last 20%: {summary['late_mean_lateral']:.4f} "
          f"+- {summary['late_std_lateral']:.4f}), {sim.marker_count} markers, {sim.step_count} steps in {wall:.0f} s "
          f"({stop_reason})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
