"""The first rate evaluation of the Segre-Silberberg channel (walls and 8 spheres) after a few
steps, saved as .npz in the initial marker order: run it against two solver trees (PYTHONPATH)
and compare, to show that an optimisation leaves the rates as they were (bitwise or to round-off).

    python benchmarks/first_rates.py --device cuda:0 --out after.npz
    python benchmarks/first_rates.py --compare before.npz after.npz
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def first_rates(device: str, steps: int) -> dict[str, np.ndarray]:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import throughput

    from solver import BatchedSimulation

    sim = BatchedSimulation([throughput.segre_silberberg_config()], device=device)
    for _ in range(steps):
        sim.step()
    integ, m = sim.integrator, sim.markers
    integ.sort()
    sim.bodies.place_markers(m, sim.cells.grid)
    integ.evaluate_rates()
    sim.bodies.compute_loads(m, sim.cells.grid, integ.params)
    order = np.argsort(m.marker_id.numpy())
    return {"drho_dt": m.drho_dt.numpy()[order], "dv_dt": m.dv_dt.numpy()[order],
            "body_force": sim.bodies.force.numpy(), "body_torque": sim.bodies.torque.numpy()}


def compare(before: str, after: str) -> str:
    a, b = np.load(before), np.load(after)
    lines = []
    for name in a.files:
        if np.array_equal(a[name], b[name]):
            lines.append(f"{name}: bitwise equal")
        else:
            lines.append(f"{name}: max |difference| {np.max(np.abs(b[name] - a[name])):.3e}, "
                         f"{np.max(np.abs(b[name] - a[name])) / np.max(np.abs(a[name])):.2e} of max |value|")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--out", default=None)
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), default=None)
    args = parser.parse_args(argv)
    if args.compare:
        print(compare(*args.compare))
        return 0
    np.savez(args.out, **first_rates(args.device, args.steps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
