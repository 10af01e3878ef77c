"""The ``pinch`` command line: thin wrappers that parse arguments and call the packages.

Heavy imports (warp, xarray) happen inside the commands, so ``pinch --help`` is instant.
"""

from __future__ import annotations

import argparse
import sys


def _validate(args: argparse.Namespace) -> int:
    from solver import validation

    if args.case == "poiseuille":
        config = validation.transient_poiseuille_config(markers_across=args.markers_across)
        times = validation.POISEUILLE_TIMES
        title = f"Transient plane Poiseuille (paper Table 1), {args.markers_across} markers across"
    else:
        config = validation.pipe_poiseuille_config(markers_across=args.markers_across)
        times = (config.time.end_time,)
        title = f"Pipe Poiseuille from rest, {args.markers_across} markers across the diameter"
    table = validation.error_table(config, times, device=args.device)
    a = table.attrs
    print(title)
    print(f"device {a['device']}, {a['markers']} markers ({a['fluid_markers']} fluid), {a['steps']} steps, "
          f"{a['wall_time']:.1f} s wall, {a['rate']:.3g} marker-evaluations/s")
    print(f"{'t [s]':>8} {'step':>7} {'RMS/u_max(t)':>13} {'RMS/u_max,steady':>17}")
    for row in table.itertuples():
        print(f"{row.time:8.3f} {row.step:7d} {row.error_over_max_now:13.4%} {row.error_over_max_steady:17.4%}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pinch", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    validate = commands.add_parser("validate", help="run a verification case against its analytical solution")
    validate.add_argument("case", choices=["poiseuille", "pipe"],
                          help="poiseuille: transient plane Poiseuille (paper Table 1); pipe: pipe flow from rest")
    validate.add_argument("--markers-across", type=int, default=20, help="fluid markers across the gap (default 20)")
    validate.add_argument("--device", default=None, help='"cpu", "cuda:0", ... (default: first GPU, else CPU)')
    validate.set_defaults(handler=_validate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
