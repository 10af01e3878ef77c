"""Warp compile and launch options of the solver's kernels, each measured on the full step.

Each variant runs in a fresh process (options are compiled in): the options are set on the
solver's kernel modules before the first launch, then the step of one case of
benchmarks/throughput.py is timed, and the first rate evaluation of the initial state
(benchmarks/first_rates.py) is kept so that the variant's rates can be compared with the default's. Prints
a table and writes JSON.

    python benchmarks/kernel_options.py --device cuda:0 --case pipe:1e6 --out options.json
    python benchmarks/kernel_options.py --device cpu --case pipe:2e4 --steps 3 --variants default,block_dim=64
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

#: The solver's modules of Warp kernels.
KERNEL_MODULES = ("solver.kernels.sph", "solver.kernels.neighbours", "solver.kernels.bodies",
                  "solver.kernels.lubrication", "solver.kernels.boundaries")

#: Variant name -> module options (Warp's set_module_options).
VARIANTS = {
    "default": {},
    "fast_math": {"fast_math": True},
    "block_dim=64": {"block_dim": 64},
    "block_dim=128": {"block_dim": 128},
    "block_dim=512": {"block_dim": 512},
    "no_grid_stride": {"default_grid_stride": False},
    "fast_math,block_dim=128": {"fast_math": True, "block_dim": 128},
}


def measure(variant: str, case: str, steps: int, device: str, rates_file: str) -> dict:
    """Times ``case`` under ``variant``'s options; saves the first evaluation's rates to ``rates_file``."""
    import importlib

    import warp as wp

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import first_rates
    import throughput

    for name in KERNEL_MODULES:
        wp.set_module_options(VARIANTS[variant], module=importlib.import_module(name))
    np.savez(rates_file, **first_rates.first_rates(device, 0, case))
    result = throughput.run_case(case, steps, device)
    result["variant"] = variant
    return result


def compare(reference: str, other: str) -> float:
    """max |rate - default rate| / max |default rate| over the arrays of first_rates."""
    import first_rates

    return max(relative for _, relative in first_rates.relative_differences(reference, other).values())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--case", default="pipe:1e6", help="a case of benchmarks/throughput.py (default pipe:1e6)")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated, of: {', '.join(VARIANTS)}")
    parser.add_argument("--out", default=None, help="JSON file for the results")
    parser.add_argument("--variant", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--rates", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.variant:
        print(json.dumps(measure(args.variant, args.case, args.steps, args.device, args.rates)))
        return 0
    variants = args.variants.split(",")
    if variants[0] != "default":
        variants.insert(0, "default")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for variant in variants:
            rates = str(Path(tmp) / f"{len(results)}.npz")
            out = subprocess.run([sys.executable, __file__, "--variant", variant, "--rates", rates, "--case", args.case,
                                  "--steps", str(args.steps), "--device", args.device],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{variant}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            r["rates_vs_default"] = compare(str(Path(tmp) / "0.npz"), rates)
            r["speed_vs_default"] = results[0]["ms_per_step"] / r["ms_per_step"] if results else 1.0
            results.append(r)
            print(f"{variant:<26} {r['ms_per_step']:8.3f} ms/step  {r['marker_evaluations_per_s']:.3e} marker-evals/s  "
                  f"x{r['speed_vs_default']:.3f}  rates differ by {r['rates_vs_default']:.2e} of their max  "
                  f"{r['device_name']}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
