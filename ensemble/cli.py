"""The ``pinch`` command line: thin wrappers that parse arguments and call the packages.

Heavy imports (warp, xarray, dask) happen inside the commands, so ``pinch --help`` is instant.
Exit status: 0 success, 1 some runs failed, 2 the command could not start (a bad campaign file,
bad options, a campaign directory driven by another manager).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .batching import GPU_BATCH_MARKERS

#: Default wall time between checkpoints of a batch [s]: an interrupted batch redoes at most this
#: much, and a write (about 64 bytes a marker) costs well under a percent of it.
CHECKPOINT_SECONDS = 600.0
#: pinch run's exit status when --stop-after left runs pending (sysexits' EX_TEMPFAIL: run it again).
STOPPED_EXIT = 75


class UsageError(Exception):
    """Options that cannot work together; the message says what to change."""


def _validate(args: argparse.Namespace) -> int:
    from solver import validation

    if args.case == "stokes-drag":
        return _validate_stokes_drag(args, validation)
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
    _print_run(a)
    print(f"{'t [s]':>8} {'step':>7} {'RMS/u_max(t)':>13} {'RMS/u_max,steady':>17}")
    for row in table.itertuples():
        print(f"{row.time:8.3f} {row.step:7d} {row.error_over_max_now:13.4%} {row.error_over_max_steady:17.4%}")
    return 0


def _print_run(a: dict) -> None:
    """The line a verification table's attrs (solver.validation.run_attributes) give of its run."""
    print(f"device {a['device']}, {a['markers']} markers ({a['fluid_markers']} fluid), {a['steps']} steps, "
          f"{a['wall_time']:.1f} s wall, {a['rate']:.3g} marker-evaluations/s")


def _validate_stokes_drag(args: argparse.Namespace, validation) -> int:
    config = validation.stokes_drag_config(markers_per_radius=args.markers_per_radius)
    table = validation.stokes_drag(config, device=args.device)
    a = table.attrs
    print(f"Sphere of {args.markers_per_radius} markers a radius held in a periodic cube of {validation.STOKES_CELL_RADII} "
          f"radii, Re = {a['reynolds_number']:.3f}: drag against the simple cubic array (Sangani & Acrivos 1982)")
    _print_run(a)
    print(f"{'t [s]':>8} {'step':>6} {'F [N]':>11} {'U [m/s]':>11} {'F/F_exact':>10} {'a_h/a':>7}")
    for row in table.itertuples():
        print(f"{row.time:8.4f} {row.step:6d} {row.force:11.4e} {row.velocity:11.4e} {row.drag_ratio:10.4f} {row.radius_ratio:7.4f}")
    print(f"over the last {validation.STOKES_AVERAGED:.0%} of the run: F/F_exact {a['drag_ratio']:.4f}, hydrodynamic radius "
          f"a_h/a {a['radius_ratio']:.4f} (halves differ by {a['radius_drift']:+.4f})")
    return 0


def _load(args: argparse.Namespace):
    from .expand import expand
    from .schema import load_campaign

    campaign = load_campaign(args.campaign, args.scale)
    return campaign, expand(campaign)


def _executor_factory(args: argparse.Namespace):
    """The executor the options ask for, as a factory, and a function that says whether it computes on GPUs."""
    dask_options = [name for name, value in (("--gpus", args.gpus), ("--workers", args.workers),
                                             ("--scheduler", args.scheduler)) if value]
    executor = args.executor or ("dask" if dask_options else "local")
    if executor == "local":
        if dask_options:
            raise UsageError(f"{', '.join(dask_options)} apply to --executor dask")
        from .executors import LocalExecutor

        return lambda: LocalExecutor(device=args.device), lambda: _local_device_is_gpu(args.device)
    if args.device:
        raise UsageError("--device applies to --executor local; dask workers take their device from --gpus")
    if args.scheduler and (args.gpus or args.workers):
        raise UsageError("--scheduler uses the workers of a running cluster; --gpus and --workers start local ones")
    if not dask_options:
        raise UsageError("--executor dask needs --gpus 0,1,... (a worker per GPU), --workers N (CPU workers) "
                         "or --scheduler tcp://HOST:PORT")
    gpus = [g.strip() for g in args.gpus.split(",") if g.strip()] if args.gpus else []
    from .executors import DaskExecutor

    # The workers of a running cluster are taken to have a GPU each, as docs/cluster.md sets them up;
    # the manager never initialises a device to find out.
    on_gpus = bool(gpus or args.scheduler)
    return lambda: DaskExecutor(gpus=gpus, cpu_workers=args.workers or 0, scheduler=args.scheduler), lambda: on_gpus


def _local_device_is_gpu(device: str | None) -> bool:
    """Whether the local executor computes on a GPU: ``device``, else $PINCH_DEVICE, else the solver's default
    (which initialises Warp here: this process is the local executor's worker)."""
    from .task import DEVICE_VARIABLE

    device = device or os.environ.get(DEVICE_VARIABLE)
    if not device:
        from solver.simulation import resolve_device

        device = resolve_device(None)
    return device.startswith("cuda")


def _run(args: argparse.Namespace) -> int:
    from .batching import default_budget
    from .manager import run_campaign
    from .store import Store

    factory, on_gpus = _executor_factory(args)
    campaign, runs = _load(args)
    store = Store.for_campaign(args.root, campaign.name)
    batch_markers = default_budget(on_gpus()) if args.batch_markers is None else args.batch_markers
    interval = args.checkpoint_every or None
    if args.stop_after is not None and (interval is None or args.stop_after <= 0):
        raise UsageError("--stop-after needs checkpoints (--checkpoint-every > 0) and a positive number of seconds")
    stop_at = None if args.stop_after is None else time.time() + args.stop_after
    if args.keep_final_state and interval is None:
        raise UsageError("--keep-final-state needs checkpoints (--checkpoint-every > 0)")
    outcome = run_campaign(campaign, runs, store, factory, retries=args.retries, batch_markers=batch_markers,
                           checkpoint_interval=interval, stop_at=stop_at, keep_final_state=args.keep_final_state)
    print(f"{campaign.name}: {outcome.done}/{outcome.total} done ({outcome.computed} computed now), "
          f"{outcome.failed} failed; store {store.directory}")
    if outcome.failed:
        print(f"see the errors with: pinch status {store.directory}")
    if outcome.pending:
        print(f"{outcome.pending} runs pending at the deadline (--stop-after), their batches checkpointed: "
              f"run the same command to resume")
        return STOPPED_EXIT if not outcome.failed else 1
    return 1 if outcome.failed else 0


def _status(args: argparse.Namespace) -> int:
    from .status import status_table
    from .store import Store

    path = Path(args.campaign)
    if path.is_dir():
        if args.scale:
            raise UsageError("--scale applies to a campaign file; a store directory holds its own expansion")
        store = Store(_campaign_directory(args))
        runs = store.manifest()["runs"]
    else:
        campaign, expanded = _load(args)
        store = Store.for_campaign(args.root, campaign.name)
        runs = [run.manifest_entry() for run in expanded]
    print(status_table(store, runs))
    return 0


def _estimate(args: argparse.Namespace) -> int:
    from .batching import default_budget
    from .estimate import estimate, find_rate, table

    campaign, runs = _load(args)
    try:
        rate = find_rate(args.rate, Path(args.benchmark) if args.benchmark else None,
                         store=Path(args.rate_from) if args.rate_from else None)
    except ValueError as exc:
        print(f"pinch estimate: {exc}", file=sys.stderr)
        return 2
    batch_markers = default_budget(on_gpus=True) if args.batch_markers is None else args.batch_markers
    print(f"{campaign.name}" + (f" (scale {campaign.scale})" if campaign.scale else "") + f": {len(runs)} runs")
    print(table(runs, estimate(runs, rate, batch_markers), rate, batch_markers))
    return 0


def _campaign_directory(args: argparse.Namespace) -> Path:
    """The store directory named by ``args.campaign``: the directory itself, or the store of a campaign file."""
    path = Path(args.campaign)
    if path.is_dir():
        if not (path / "manifest.json").exists():
            raise UsageError(f"{path} is not a campaign directory (no manifest.json)")
        return path
    from .schema import load_campaign
    from .store import Store

    store = Store.for_campaign(args.root, load_campaign(path, None).name)
    if not store.manifest_path.exists():
        raise UsageError(f"{store.directory} holds no runs of {path} yet: run it first (pinch run {path})")
    return store.directory


def _refresh_interim(directory: Path, in_progress: bool) -> None:
    """With --in-progress, each checkpointed run's samples so far written as its interim.nc."""
    if not in_progress:
        return
    from .interim import write_interim_results
    from .store import Store

    written = write_interim_results(Store(directory))
    if written is None:
        print(f"{directory.name}: no checkpoints, so the runs in progress enter as their interim.nc holds them")
    else:
        print(f"{directory.name}: {len(written)} runs in progress, collected to their last checkpoint")


def _collect(args: argparse.Namespace) -> int:
    from analysis import collect, write_collection

    directory = _campaign_directory(args)
    _refresh_interim(directory, args.in_progress)
    dataset = collect(directory, in_progress=args.in_progress, diverged=args.diverged)
    out = write_collection(dataset, args.output or directory / "collection.nc")
    print(f"{directory.name}: {dataset.sizes.get('run', 0)} runs collected into {out}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from reports import build_report

    directory = _campaign_directory(args)
    _refresh_interim(directory, args.in_progress)
    html = build_report(directory, args.output or directory / "report", references=args.reference,
                        in_progress=args.in_progress, diverged=args.diverged)
    print(f"{directory.name}: report {html} (figures and metrics.json beside it)")
    return 0


def _root_default() -> str:
    from .store import default_root

    return str(default_root())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pinch", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    validate = commands.add_parser("validate", help="run a verification case against its analytical solution")
    validate.add_argument("case", choices=["poiseuille", "pipe", "stokes-drag"],
                          help="poiseuille: transient plane Poiseuille (paper Table 1); pipe: pipe flow from rest; "
                               "stokes-drag: a held sphere's drag and hydrodynamic radius in a periodic cube")
    validate.add_argument("--markers-across", type=int, default=20, help="fluid markers across the gap (default 20)")
    validate.add_argument("--markers-per-radius", type=int, default=3,
                          help="stokes-drag: markers per sphere radius (default 3, the paper's)")
    validate.add_argument("--device", default=None, help='"cpu", "cuda:0", ... (default: first GPU, else CPU)')
    validate.set_defaults(handler=_validate)

    def campaign_arguments(p: argparse.ArgumentParser, what: str) -> None:
        p.add_argument("campaign", help=what)
        p.add_argument("--scale", default=None, help="apply the file's [scale.NAME] overrides (e.g. ci, gpu, paper)")

    def in_progress_argument(p: argparse.ArgumentParser) -> None:
        p.add_argument("--in-progress", action="store_true",
                       help="also take the runs not yet done, with their samples up to their batch's last checkpoint")
        p.add_argument("--diverged", action="store_true",
                       help="also take the runs that diverged, with their samples up to the divergence (diverged.nc)")

    def root_argument(p: argparse.ArgumentParser) -> None:
        p.add_argument("--root", default=_root_default(),
                       help="run store root; the campaign lives in ROOT/<name> (default: $PINCH_RUNS, else ./runs)")

    run = commands.add_parser("run", help="run a campaign's runs that are not done yet (resumes, retries)")
    campaign_arguments(run, "campaign file (TOML)")
    root_argument(run)
    run.add_argument("--executor", choices=["local", "dask"], default=None,
                     help="local: in this process, one device (default); dask: dask.distributed workers")
    run.add_argument("--device", default=None, help='local executor: "cpu", "cuda:0", ... (default: first GPU, else CPU)')
    run.add_argument("--gpus", default=None, help="dask: comma-separated GPU ids, one single-threaded worker each")
    run.add_argument("--workers", type=int, default=None, help="dask: CPU-only worker processes to start")
    run.add_argument("--scheduler", default=None, help="dask: address of a running scheduler, e.g. tcp://host:8786")
    run.add_argument("--retries", type=int, default=2, help="further attempts for a run whose batch failed as a whole (default 2); "
                     "a run that diverged gets one attempt")
    run.add_argument("--batch-markers", type=int, default=None, metavar="N",
                     help="markers per batch of runs a worker advances together; 0 or 1: one run per batch "
                          f"(default: {GPU_BATCH_MARKERS} on GPUs, else 0)")
    run.add_argument("--checkpoint-every", type=float, default=CHECKPOINT_SECONDS, metavar="SECONDS",
                     help="wall time between checkpoints of a batch in progress, from which an interrupted "
                          f"pinch run resumes it; 0: none (default: {CHECKPOINT_SECONDS:g})")
    run.add_argument("--stop-after", type=float, default=None, metavar="SECONDS",
                     help="for a job with a time limit: after this much wall time start no batch, and have each "
                          "running batch write its checkpoint at its next health check and stop; its runs stay "
                          f"pending for the next pinch run (exit status {STOPPED_EXIT} then)")
    run.add_argument("--keep-final-state", action="store_true",
                     help="keep each finished batch's state in the store (final/), so that the same runs with a "
                          "later end time (time.end_time or end_time_star) go on from it instead of starting "
                          "afresh; a batch goes on from a kept state whenever there is one")
    run.set_defaults(handler=_run)

    status = commands.add_parser("status", help="table of a campaign's runs: states, failures and their errors")
    campaign_arguments(status, "campaign file (TOML) or campaign store directory")
    root_argument(status)
    status.set_defaults(handler=_status)

    estimate = commands.add_parser("estimate", help="markers, steps and projected GPU-hours per run and in total")
    campaign_arguments(estimate, "campaign file (TOML)")
    estimate.add_argument("--rate", type=float, default=None, help="marker-evaluations per second to assume")
    estimate.add_argument("--benchmark", default=None,
                          help="throughput JSON of benchmarks/throughput.py (default: newest in reports/benchmarks/)")
    estimate.add_argument("--rate-from", default=None, metavar="STORE",
                          help="a campaign store directory: the rate its finished runs ran at (on the device most "
                               "of them used), for a campaign like it")
    estimate.add_argument("--batch-markers", type=int, default=None, metavar="N",
                          help="markers per batch, as pinch run packs them; each run's rate is its batch's "
                               f"(default: {GPU_BATCH_MARKERS}, the GPU default; 0 or 1: one run per batch)")
    estimate.set_defaults(handler=_estimate)

    collect = commands.add_parser("collect", help="the campaign's finished runs as one dataset (netCDF4)")
    collect.add_argument("campaign", help="campaign store directory, or the campaign file (TOML)")
    root_argument(collect)
    collect.add_argument("-o", "--output", default=None, help="netCDF4 file (default: CAMPAIGN_DIR/collection.nc)")
    in_progress_argument(collect)
    collect.set_defaults(handler=_collect)

    report = commands.add_parser("report", help="HTML report, PNG figures and metrics.json of a campaign")
    report.add_argument("campaign", help="campaign store directory, or the campaign file (TOML)")
    root_argument(report)
    report.add_argument("-o", "--output", default=None, help="output directory (default: CAMPAIGN_DIR/report)")
    in_progress_argument(report)
    report.add_argument("--reference", action="append", default=None,
                        help="a shipped reference name or a CSV in the schema of docs/reference-data.md (repeatable)")
    report.set_defaults(handler=_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for option in ("retries", "workers", "batch_markers", "checkpoint_every"):
        if (getattr(args, option, None) or 0) < 0:
            print(f"pinch: error: --{option.replace('_', '-')} must be >= 0", file=sys.stderr)
            return 2
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        print("pinch: interrupted; runs in progress are pending again, and running the same command resumes "
              "them (from their batch's checkpoint where one was written)", file=sys.stderr)
        return 130
    except Exception as exc:
        from .lock import LockHeld
        from .tables import CampaignError

        if isinstance(exc, (CampaignError, LockHeld, UsageError)):
            print(f"pinch: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
