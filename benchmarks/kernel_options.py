"""Warp compile and launch options of the solver's kernels, each measured on the full step.

Each variant runs in a fresh process (options are compiled in): the options are set on the
solver's kernel modules before the first launch, then the step of one case of
benchmarks/throughput.py is timed, and a rate evaluation after a few steps (benchmarks/first_rates.py)
is kept so that the variant's rates can be compared with the default's. The comparison is judged
against round-off: the default's rates after a one-ulp move of the fluid's positions. Prints a
table and writes JSON.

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


#: Steps before the rates are compared (a lattice at rest would compare round-off with round-off).
RATE_STEPS = 5


def round_off_file(rates_file: str) -> str:
    """Where the default variant keeps its rates after the one-ulp move."""
    return rates_file.replace(".npz", "_ulp.npz")


def measure(variant: str, case: str, steps: int, device: str, rates_file: str) -> dict:
    """Times ``case`` under ``variant``'s options; saves its rates to ``rates_file`` (the default
    variant also its rates after the one-ulp move, to ``round_off_file``)."""
    import importlib

    import warp as wp

    from solver.kernels import KERNEL_MODULES

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import first_rates
    import throughput

    for name in KERNEL_MODULES:
        wp.set_module_options(VARIANTS[variant], module=importlib.import_module(name))
    np.savez(rates_file, **first_rates.first_rates(device, RATE_STEPS, case))
    if variant == "default":
        np.savez(round_off_file(rates_file), **first_rates.first_rates(device, RATE_STEPS, case, perturb_ulp=True))
    result = throughput.run_case(case, steps, device)
    result["variant"] = variant
    return result


def compare(reference: str, other: str) -> tuple[float, float]:
    """(max over the arrays of first_rates of max |rate - default| / max |default|, and max over
    the arrays of that divided by the same measure of the default's one-ulp move): the second is
    at most about 1 for a variant that differs by round-off only."""
    import first_rates

    differences = first_rates.relative_differences(reference, other)
    round_off = first_rates.relative_differences(reference, round_off_file(reference))
    largest = max(relative for _, relative in differences.values())
    return largest, max(differences[a][1] / round_off[a][1] for a in differences)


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
            r["rates_vs_default"], r["rates_vs_round_off"] = compare(str(Path(tmp) / "0.npz"), rates)
            r["speed_vs_default"] = results[0]["ms_per_step"] / r["ms_per_step"] if results else 1.0
            results.append(r)
            print(f"{variant:<26} {r['ms_per_step']:8.3f} ms/step  {r['marker_evaluations_per_s']:.3e} marker-evals/s  "
                  f"x{r['speed_vs_default']:.3f}  rates differ by {r['rates_vs_default']:.2e} of their max, "
                  f"{r['rates_vs_round_off']:.2f} x a one-ulp move  "
                  f"{r['device_name']}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
