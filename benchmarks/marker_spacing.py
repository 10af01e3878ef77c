"""How close the fluid markers come to each other along a run: the pairing instability's signature.

A run of cylinder_2d with the volume held and a background pressure of 5 Pa diverged at step 9 270
with non-finite values (2026-12-21). Its fluid markers had paired: at t* = 7.75 half of them had
a neighbour nearer than 0.56 dx (1 dx on the initial lattice) and the two that diverged sat on the
same float32 position, where the kernel gradient of Eq. 1 divides zero by zero. The density
error stayed below 0.3%; runs since 94b3937 record the fraction of paired markers and the nearest
pair at each sample (datasets' paired_fraction, nearest_fluid_spacing). For a run from before, or
for the whole distribution rather than those two numbers, this script re-runs a run's
config.json from its start on the CPU and prints, at the times asked for, the distribution of
each fluid marker's distance to its nearest fluid neighbour in units of dx (exactly, with a k-d
tree over the periodic box).

    python benchmarks/marker_spacing.py RUN/config.json --times-star 0.5 1 2 4

t* = t V_mean / L as everywhere in pinch (solver.dimensionless.convective_time).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from solver.config import SimulationConfig, periodic_lengths  # noqa: E402
from solver.dimensionless import convective_time  # noqa: E402
from solver.geometry import FLUID  # noqa: E402
from solver.simulation import Simulation  # noqa: E402

#: A box length along the walled axes far larger than any domain [m], so that no pair wraps there.
UNWRAPPED = 1.0e3


def nearest_fluid_distances(x: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Distance of each point to its nearest other point [the units of x], periodic in ``box``."""
    wrapped = np.mod(x, box)
    distances, _ = cKDTree(wrapped, boxsize=box).query(wrapped, k=2)
    return distances[:, 1]


def periodic_box(config: SimulationConfig) -> np.ndarray:
    """The box a k-d tree wraps in [m]: the periodic lengths, and along a walled axis a length no pair reaches across."""
    return np.array([UNWRAPPED if length is None else length for length in periodic_lengths(config.domain)])


def spacing_summary(distances: np.ndarray) -> str:
    """One line: minimum, 1st percentile, median, and the fractions below 0.5 and 0.8 [dx]."""
    return (f"min {distances.min():.3f}  p1 {np.percentile(distances, 1):.3f}  median {np.median(distances):.3f}  "
            f"below 0.5: {(distances < 0.5).mean():.4f}  below 0.8: {(distances < 0.8).mean():.4f}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path, help="a run's config.json (run store: runs/<id>/config.json)")
    parser.add_argument("--times-star", type=float, nargs="+", required=True, help="times t* to report at")
    args = parser.parse_args(argv)
    config = SimulationConfig.from_json(args.config.read_text())
    sim = Simulation(config, device="cpu")
    box = periodic_box(config)
    unit = convective_time(config.domain, config.fluid, config.body_force)

    def report() -> None:
        state = sim.markers.to_numpy()
        fluid = state["x"][state["kind"] == FLUID, :3].astype(np.float64)
        distances = nearest_fluid_distances(fluid, box) / config.spacing
        print(f"t* = {sim.time / unit:6.2f}  step {sim.step_count:6d}  {spacing_summary(distances)}", flush=True)

    report()
    for target in sorted(args.times_star):
        while sim.time / unit < target and sim.running():
            sim.step()
        report()


if __name__ == "__main__":
    main()
