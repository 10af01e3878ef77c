"""A rate evaluation of a case of benchmarks/throughput.py (default: the Segre-Silberberg channel,
walls and 8 spheres) after a few steps, saved as .npz in the initial marker order: run it against
two solver trees (PYTHONPATH), or two sets of compile options, and compare, to show that an
optimisation leaves the rates as they were (bitwise or to round-off).

    python benchmarks/first_rates.py --device cuda:0 --out after.npz
    python benchmarks/first_rates.py --compare before.npz after.npz

What float32 round-off alone does to these rates: ``--perturb-ulp`` moves each fluid marker's
coordinates by one unit in the last place, up or down at random, before the evaluation. Its
difference from the unperturbed rates is the scale against which an optimisation's difference
is "to round-off": the pair sums cancel (a near-equilibrium marker's rate is far smaller than its
pair terms), so one ulp of the input moves them by much more than one ulp of their maximum.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def moved_by_one_ulp(x: np.ndarray, selected: np.ndarray, seed: int = 0) -> np.ndarray:
    """float32 positions x (n, 3) with each coordinate of the ``selected`` rows moved by one ulp,
    up or down at random; the other rows as they were."""
    towards = np.full_like(x, np.inf)  # float32, so that the step is a float32 ulp
    towards[np.random.default_rng(seed).random(x.shape) < 0.5] = -np.inf
    return np.where(selected[:, None], np.nextafter(x, towards), x)


def first_rates(device: str, steps: int, case: str = "segre_silberberg",
                perturb_ulp: bool = False) -> dict[str, np.ndarray]:
    """drho/dt and dv/dt (and the bodies' force and torque, if any) of ``case`` after ``steps`` steps;
    perturb_ulp: the fluid markers' coordinates moved by one ulp each, at random, first."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import throughput

    from solver import BatchedSimulation
    from solver.kernels.sph import FLUID

    sim = BatchedSimulation(throughput.configs_of(case), device=device)
    for _ in range(steps):
        sim.step()
    integ, m = sim.integrator, sim.markers
    integ.sort()
    if sim.bodies:
        sim.bodies.place_markers(m, sim.cells.grid)
    if perturb_ulp:
        m.x.assign(moved_by_one_ulp(m.x.numpy(), m.kind.numpy() == FLUID))
    integ.evaluate_rates()
    order = np.argsort(m.marker_id.numpy())
    rates = {"drho_dt": m.drho_dt.numpy()[order], "dv_dt": m.dv_dt.numpy()[order]}
    if sim.bodies:
        sim.bodies.compute_loads(m, sim.cells.grid, integ.params)
        rates.update(body_force=sim.bodies.force.numpy(), body_torque=sim.bodies.torque.numpy())
    return rates


def relative_differences(before: str, after: str) -> dict[str, tuple[float, float]]:
    """Per array of two first_rates files: (max |after - before|, that over max |before|)."""
    a, b = np.load(before), np.load(after)
    out = {}
    for name in a.files:
        largest = float(np.max(np.abs(b[name] - a[name])))
        out[name] = (largest, largest / float(np.max(np.abs(a[name]))))
    return out


def compare(before: str, after: str) -> str:
    lines = []
    for name, (largest, relative) in relative_differences(before, after).items():
        lines.append(f"{name}: bitwise equal" if largest == 0.0 else
                     f"{name}: max |difference| {largest:.3e}, {relative:.2e} of max |value|")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--out", default=None)
    parser.add_argument("--perturb-ulp", action="store_true",
                        help="move each fluid coordinate by one ulp first (the round-off scale)")
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), default=None)
    args = parser.parse_args(argv)
    if args.compare:
        print(compare(*args.compare))
        return 0
    np.savez(args.out, **first_rates(args.device, args.steps, perturb_ulp=args.perturb_ulp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
