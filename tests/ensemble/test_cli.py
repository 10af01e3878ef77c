"""The pinch command line: run, status, estimate, their options, and the progress display."""

from __future__ import annotations

import dataclasses
import io
import json
import subprocess
import sys

import pytest

from ensemble.cli import build_parser, main
from ensemble.estimate import DEFAULT_RATE, MarkerCounts, estimate, find_rate, step_limit, steps
from ensemble.expand import expand
from ensemble.progress import Progress
from ensemble.schema import load_campaign
from solver import Simulation

from .conftest import REPO


def test_help_is_instant_and_imports_no_heavy_package():
    code = ("import sys; from ensemble.cli import build_parser; build_parser().format_help(); "
            "print(sorted(m for m in ('warp', 'dask', 'distributed', 'xarray', 'netCDF4', 'solver') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_validate_keeps_its_arguments():
    args = build_parser().parse_args(["validate", "pipe", "--markers-across", "12", "--device", "cpu"])
    assert (args.case, args.markers_across, args.device) == ("pipe", 12, "cpu")
    args = build_parser().parse_args(["validate", "stokes-drag", "--markers-per-radius", "4"])
    assert (args.case, args.markers_per_radius) == ("stokes-drag", 4)


def test_validate_stokes_drag_prints_each_interval_and_the_hydrodynamic_radius(capsys):
    """The coarsest sphere (2 markers a radius, 4 096 markers, about 5 s): ten intervals, then the
    window's averages, with a_h/a where the solver test puts it (0.879 on a CPU)."""
    assert main(["validate", "stokes-drag", "--markers-per-radius", "2", "--device", "cpu"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("Sphere of 2 markers a radius held in a periodic cube of 8 radii")
    assert len([line for line in lines if line.strip()[:1].isdigit()]) == 10
    radius = float(lines[-1].split("a_h/a ")[1].split()[0])
    assert 0.8 < radius < 0.95


@pytest.mark.parametrize("options, message", [
    (["--gpus", "0", "--executor", "local"], "--gpus apply to --executor dask"),
    (["--executor", "dask"], "--executor dask needs --gpus 0,1,... (a worker per GPU), --workers N"),
    (["--scheduler", "tcp://h:8786", "--workers", "2"], "--scheduler uses the workers of a running cluster"),
    (["--executor", "dask", "--workers", "1", "--device", "cpu"], "--device applies to --executor local"),
    (["--keep-final-state", "--checkpoint-every", "0"], "--keep-final-state needs checkpoints"),
])
def test_executor_options_that_cannot_work_together(tiny, tmp_path, capsys, options, message):
    assert main(["run", str(tiny()), "--root", str(tmp_path / "s"), *options]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("command", ["run", "estimate"])
def test_a_negative_batch_budget_is_refused_naming_the_option(tiny, tmp_path, capsys, command):
    root = ["--root", str(tmp_path / "s")] if command == "run" else []
    assert main([command, str(tiny()), *root, "--batch-markers", "-1"]) == 2
    assert "pinch: error: --batch-markers must be >= 0" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("options, environment, on_gpus", [
    (["--gpus", "0,1"], None, True),
    (["--scheduler", "tcp://h:8786"], None, True),   # a running cluster's workers are taken to have GPUs
    (["--workers", "2"], None, False),
    (["--gpus", "0", "--workers", "1"], None, True),
    (["--device", "cuda:1"], None, True),
    (["--device", "cpu"], "cuda:0", False),
    ([], "cuda:0", True),                             # the local executor's device: $PINCH_DEVICE
    ([], None, False),                                # else the solver's default, here the CPU
])
def test_batches_are_on_by_default_where_the_executor_computes_on_gpus(monkeypatch, options, environment, on_gpus):
    from ensemble.cli import _executor_factory
    from ensemble.task import DEVICE_VARIABLE

    if environment is None:
        monkeypatch.delenv(DEVICE_VARIABLE, raising=False)
    else:
        monkeypatch.setenv(DEVICE_VARIABLE, environment)
    _, gpus = _executor_factory(build_parser().parse_args(["run", "c.toml", *options]))  # no executor is started
    assert gpus() is on_gpus


def test_status_shows_states_and_the_errors_of_failures(tiny, tmp_path, capsys):
    path = tiny(replicas=1, end_time=0.2, sample_interval=0.1,
                extra="control_interval = 2\n\n[sweep]\nbase.time.fixed_time_step = [3.0e-3, 0.05]\n")
    root = str(tmp_path / "s")
    assert main(["run", str(path), "--root", root, "--device", "cpu", "--retries", "0"]) == 1
    capsys.readouterr()
    assert main(["status", str(path), "--root", root]) == 0
    by_file = capsys.readouterr().out
    assert main(["status", str(tmp_path / "s" / "tiny")]) == 0
    by_directory = capsys.readouterr().out
    assert by_file == by_directory
    lines = by_file.splitlines()
    assert lines[0].endswith("tiny: 2 runs")
    assert " done " in lines[2] and "base.time.fixed_time_step=0.003" in lines[2]
    assert " failed " in lines[3] and "base.time.fixed_time_step=0.05" in lines[3]
    assert "totals: 0 pending, 0 running, 1 done, 1 failed" in by_file
    assert "(failed, 1 attempts): SimulationDiverged: simulation diverged at t = 0.1 s (step 2): CFL violated" in by_file
    assert by_file.rstrip().endswith("diverged.nc") and "its samples up to then: " in by_file


def test_estimate_counts_the_markers_and_steps_a_run_takes(tiny):
    runs = expand(load_campaign(tiny(replicas=1, end_time=0.1, sample_interval=0.05)))
    (cost,) = estimate(runs, find_rate(rate=1e6))
    ds = Simulation(runs[0].config, device="cpu").run()
    assert cost.markers == ds.attrs["fluid_markers"] + ds.attrs["boundary_markers"]
    assert cost.steps == pytest.approx(ds.attrs["steps"], rel=0.1)
    assert cost.evaluations == cost.markers * 2 * cost.steps
    assert cost.gpu_hours == pytest.approx(cost.evaluations / 1e6 / 3600)
    assert (cost.batch, cost.batch_markers) == (0, cost.markers)


def test_estimate_counts_one_evaluation_a_step_for_the_adams_bashforth_scheme(tiny):
    """The same run with time.integrator = "adams_bashforth3": its steps at its own stable step
    (the viscous limit 0.7 of 3/11 as long), one rate evaluation each."""
    runs = expand(load_campaign(tiny(replicas=1, end_time=0.1, sample_interval=0.05)))
    config = runs[0].config
    multistep = [dataclasses.replace(runs[0], config=config.replace(
        time=dataclasses.replace(config.time, integrator="adams_bashforth3")))]
    (midpoint,), (cost,) = estimate(runs, find_rate(rate=1e6)), estimate(multistep, find_rate(rate=1e6))
    assert cost.steps == steps(multistep[0].config) >= midpoint.steps
    assert cost.evaluations == cost.markers * cost.steps
    assert cost.gpu_hours == pytest.approx(cost.evaluations / 1e6 / 3600)


def test_each_scheme_is_costed_at_its_own_measured_rate_or_the_table_says_which_stood_in(tiny, tmp_path):
    """A benchmark of both schemes costs each run at its own; one of the midpoint rule only (older
    benchmarks name no scheme) costs an Adams-Bashforth run at the midpoint rate per evaluation and
    says that this is a lower bound, since the step's fixed work is shared by half the evaluations."""
    from ensemble.estimate import measured_rate, table

    runs = expand(load_campaign(tiny(replicas=1, end_time=0.1, sample_interval=0.05)))
    config = runs[0].config
    multistep = [dataclasses.replace(runs[0], config=config.replace(
        time=dataclasses.replace(config.time, integrator="adams_bashforth3")))]
    both = tmp_path / "both.json"
    both.write_text(json.dumps({"results": [
        {"markers": 1000, "marker_evaluations_per_s": 2e7, "device_name": "NVIDIA H200", "integrator": "midpoint"},
        {"markers": 1000, "marker_evaluations_per_s": 1.2e7, "device_name": "NVIDIA H200",
         "integrator": "adams_bashforth3"}]}))
    rate = measured_rate(both)
    assert rate.at(1000) == pytest.approx(2e7) and rate.at(1000, "adams_bashforth3") == pytest.approx(1.2e7)
    assert "midpoint: 1 size, 1000 markers; adams_bashforth3: 1 size" in rate.source
    (cost,) = estimate(multistep, rate)
    assert cost.gpu_hours == pytest.approx(cost.evaluations / 1.2e7 / 3600)
    assert "note:" not in table(multistep, [cost], rate)

    older = tmp_path / "older.json"
    older.write_text(json.dumps({"results": [{"markers": 1000, "marker_evaluations_per_s": 2e7}]}))
    rate = measured_rate(older)
    assert rate.measured_with("midpoint") and not rate.measured_with("adams_bashforth3")
    (cost,) = estimate(multistep, rate)
    assert cost.gpu_hours == pytest.approx(cost.evaluations / 2e7 / 3600)
    note = table(multistep, [cost], rate).splitlines()[-1]
    assert note.startswith("note: 1 runs step by adams_bashforth3, which the rate was not measured with")
    assert "costed at the midpoint rate" in note and "a lower bound" in note
    assert "note:" not in table(runs, estimate(runs, rate), rate)
    assert "note:" not in table(multistep, estimate(multistep, find_rate(rate=1e6)), find_rate(rate=1e6))


JITTERED_SPHERES = """
[campaign]
name = "jittered_spheres"
replicas = 3
seed = 7

[base]
domain = "pipe"
radius = 1.0e-3
reynolds = 5.0
markers_per_body_radius = 2
length_in_body_radii = 8
jitter = 0.2

[base.body]
shape = "sphere"
radius_ratio = 0.25

[base.time]
end_time = 0.01
sample_interval = 0.005

[placement]
bodies = 1
"""


def test_marker_counts_are_exact_where_bodies_cut_the_jittered_markers(tmp_path):
    """Jittered markers that land in a body are removed, so there the count depends on the seed."""
    from solver.geometry import build_markers

    path = tmp_path / "spheres.toml"
    path.write_text(JITTERED_SPHERES)
    runs = expand(load_campaign(path))
    count = MarkerCounts()
    exact = [build_markers(r.config).count for r in runs]
    assert [count(r.config) for r in runs] == exact
    assert len(set(exact)) > 1  # the seeds give different counts: no count may be shared between them
    fluid_only = [r.config.replace(bodies=()) for r in runs]
    assert [count(c) for c in fluid_only] == [build_markers(fluid_only[0]).count] * 3
    assert len(count.counted) == len(runs) + 1  # fluid-only runs share one count


def test_estimate_takes_the_rate_from_a_benchmark_or_says_it_assumes_one(tiny, tmp_path, capsys, monkeypatch):
    path = tiny(replicas=2)
    bench = tmp_path / "bench" / "h100.json"
    bench.parent.mkdir()
    bench.write_text(json.dumps({"results": [
        {"markers": 1000, "reach": 2, "marker_evaluations_per_s": 1e7, "device_name": "NVIDIA H100"},
        {"markers": 100000, "reach": 2, "marker_evaluations_per_s": 1e9, "device_name": "NVIDIA H100"},
        {"markers": 1000, "reach": 1, "marker_evaluations_per_s": 5e6, "device_name": "NVIDIA H100"},
        {"markers": 1000, "reach": 2, "marker_evaluations_per_s": 9e7, "device_name": "NVIDIA H100", "captured_steps": True}]}))
    captured_only = tmp_path / "bench" / "h100_captured.json"
    captured_only.write_text(json.dumps({"measured": "2099-01-01T00:00:00+00:00", "results": [
        {"markers": 1000, "reach": 2, "marker_evaluations_per_s": 9e7, "device_name": "NVIDIA H100", "captured_steps": True}]}))
    rate = find_rate(directory=bench.parent)  # the newer file holds captured steps only, which campaigns do not run
    assert rate.source.startswith(f"measured: {bench} (NVIDIA H100; 2 sizes")
    assert rate.at(10000) == pytest.approx(1e8) and rate.at(10) == pytest.approx(1e7)
    assert find_rate(directory=tmp_path / "none").at(5) == DEFAULT_RATE

    runs = expand(load_campaign(path))
    markers = 1134
    for options, rate_at, batches in [(["--batch-markers", "0"], markers, "one run per batch (--batch-markers 0)"),
                                      ([], 2 * markers, "up to 4000000 markers (--batch-markers 4000000): 1 of 2 runs")]:
        # Batched (the default), both runs advance in one batch of 2 x 1134 markers, at that size's rate.
        assert main(["estimate", str(path), "--benchmark", str(bench), *options]) == 0
        out = capsys.readouterr().out
        hours = markers * 2 * steps(runs[0].config) / rate.at(rate_at) / 3600
        row = out.splitlines()[2].split()
        assert row[:5] == [runs[0].id, "0", str(markers), str(steps(runs[0].config)), step_limit(runs[0].config)]
        assert float(row[6]) == pytest.approx(hours, rel=1e-2)
        total = out.splitlines()[-3].split()
        assert total[0] == "total" and float(total[-1]) == pytest.approx(2 * hours, rel=1e-2)
        assert out.splitlines()[-2] == f"rate: {rate.source}"
        assert out.splitlines()[-1].startswith(f"batches: {batches}")
    monkeypatch.chdir(tmp_path)  # no reports/benchmarks/ here: the assumed rate is used and said so
    assert main(["estimate", str(path)]) == 0
    assert "rate: ASSUMED 2e+08 marker-evaluations/s" in capsys.readouterr().out


FIXED_STEP = """
[sweep]
base.time.fixed_time_step = [1.0e-3]
"""


def test_estimate_at_the_rate_a_store_ran_at_gives_back_its_wall_time(tiny, tmp_path, capsys):
    """--rate-from STORE: a batch of two tiny runs (a fixed step, so the estimate's steps are exact)
    is run into a store; the campaign estimated at the rate its batch ran at costs the batch's wall time."""
    from ensemble.executors import LocalExecutor
    from ensemble.manager import run_campaign
    from ensemble.store import Store

    path = tiny(replicas=2, end_time=0.02, sample_interval=0.01, extra=FIXED_STEP)
    campaign = load_campaign(path)
    runs = expand(campaign)
    store = Store.for_campaign(tmp_path / "store", campaign.name)
    run_campaign(campaign, runs, store, lambda: LocalExecutor(device="cpu"), say=lambda *a: None, batch_markers=10**6)
    status = store.status(runs[0].id)
    assert (status.batch_size, status.steps) == (2, steps(runs[0].config))
    rate = find_rate(store=store.directory)
    assert rate.source.startswith(f"measured in campaign runs: {store.directory} ({status.device_name}; 2 runs; 1 batch,")
    costs = estimate(runs, rate, batch_markers=10**6)
    assert sum(c.gpu_hours for c in costs) * 3600 == pytest.approx(status.wall_time, rel=1e-9)
    assert main(["estimate", str(path), "--rate-from", str(store.directory), "--batch-markers", str(10**6)]) == 0
    assert f"rate: {rate.source}" in capsys.readouterr().out
    assert main(["estimate", str(path), "--rate-from", str(tmp_path)]) == 2
    assert "not a campaign store" in capsys.readouterr().err


def test_the_default_benchmark_is_the_latest_measured_not_the_latest_touched(tmp_path):
    """A fresh clone gives every file the same modification time: the "measured" date decides, and a
    JSON that is not a throughput table (another benchmark's) is passed over."""
    import os

    def write(name, measured, rate):
        path = tmp_path / name
        body = {"results": [{"markers": 1000, "marker_evaluations_per_s": rate, "device_name": name}]}
        path.write_text(json.dumps(({"measured": measured} if measured else {}) | body))
        os.utime(path, (1e9, 1e9))

    write("a_new.json", "2026-12-13T18:00:00+00:00", 2e8)
    write("b_old.json", "2026-12-01T10:00:00+00:00", 1e8)
    write("c_undated.json", None, 5e7)
    (tmp_path / "z_options.json").write_text(json.dumps({"variants": []}))
    os.utime(tmp_path / "z_options.json", (2e9, 2e9))
    assert find_rate(directory=tmp_path).at(1000) == pytest.approx(2e8)


def test_progress_redraws_a_bar_on_a_terminal_and_prints_throttled_lines_elsewhere():
    tty = io.StringIO()
    p = Progress(4, already=1, stream=tty, tty=True)
    p.update(2, 0, 1)
    p.update(2, 1, 0)
    p.finish()
    frames = tty.getvalue().split("\r")[1:]
    assert frames[0].startswith("[############............] 2/4 done, 0 failed, 1 running")
    assert frames[-1].startswith("[##################......] 2/4 done, 1 failed, 0 running")
    assert frames[-1].endswith("\n")

    log = io.StringIO()
    p = Progress(4, stream=log, tty=False, interval=3600)
    p.update(1, 0, 1)
    p.update(2, 0, 1)  # within the interval: not printed
    p.update(4, 0, 0)
    p.finish()          # the end is always printed
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in log.getvalue()
    assert lines[0].startswith("1/4 done, 0 failed, 1 running") and "ETA" in lines[0]
    assert lines[1].startswith("4/4 done, 0 failed, 0 running") and lines[1].endswith("ETA 0:00:00")
