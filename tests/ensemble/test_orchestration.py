"""Running campaigns with the real solver on tiny fluid-only configs: executors, resume, failures, lock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter

import numpy as np
import pytest
import xarray as xr

from ensemble.executors import DaskExecutor, LocalExecutor
from ensemble.expand import expand
from ensemble.manager import run_campaign
from ensemble.schema import load_campaign
from ensemble.status import status_table
from ensemble.store import Store

from .conftest import REPO, pinch
from .helpers import DIE_FLAG, die_after_first_checkpoint, die_once


def quiet(_message: str) -> None:
    pass


def run(path, root, factory, retries=2, scale=None, batch_markers=0, checkpoint_interval=None, stop_at=None,
        keep_final_state=False):
    campaign = load_campaign(path, scale)
    runs = expand(campaign)
    store = Store.for_campaign(root, campaign.name)
    return run_campaign(campaign, runs, store, factory, retries=retries, say=quiet, batch_markers=batch_markers,
                        checkpoint_interval=checkpoint_interval, stop_at=stop_at,
                        keep_final_state=keep_final_state), store, runs


def datasets(store, runs):
    out = {}
    for r in runs:
        with xr.open_dataset(store.result_path(r.id), engine="netcdf4") as ds:
            out[r.id] = ds.load()
    return out


DASK_SCRIPT = """
import json, sys
from ensemble.executors import DaskExecutor
from ensemble.expand import expand
from ensemble.manager import run_campaign
from ensemble.schema import load_campaign
from ensemble.status import status_table
from ensemble.store import Store
from warp._src import context

if __name__ == "__main__":
    campaign = load_campaign(sys.argv[1])
    runs = expand(campaign)
    outcome = run_campaign(campaign, runs, Store.for_campaign(sys.argv[2], campaign.name),
                           lambda: DaskExecutor(cpu_workers=2), say=lambda m: None, batch_markers=int(sys.argv[3]),
                           checkpoint_interval=1e-6)
    print(json.dumps({"done": outcome.done, "warp_initialised_here": context.runtime is not None}))
"""


def test_local_and_dask_executors_complete_a_campaign_with_identical_results(tiny, tmp_path):
    """Locally one run at a time; on two dask workers in batches of two runs (2 x 1134 markers),
    asked to checkpoint at every health check (none is left at the end)."""
    path = tiny(replicas=8)
    outcome, local_store, runs = run(path, tmp_path / "local", lambda: LocalExecutor(device="cpu"))
    assert (outcome.total, outcome.done, outcome.failed, outcome.computed) == (8, 8, 0, 8)

    script = tmp_path / "dask_run.py"
    script.write_text(DASK_SCRIPT)
    out = subprocess.run([sys.executable, str(script), str(path), str(tmp_path / "dask"), str(2 * 1134)], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report == {"done": 8, "warp_initialised_here": False}  # the dask manager never touched a device

    dask_store = Store.for_campaign(tmp_path / "dask", "tiny")
    assert not list(dask_store.directory.glob("checkpoints/*"))
    local, remote = datasets(local_store, runs), datasets(dask_store, runs)
    for run_id, ds in local.items():
        for name in ds.data_vars:
            np.testing.assert_array_equal(ds[name].values, remote[run_id][name].values)
        assert ds.attrs["run_id"] == run_id and ds.attrs["campaign"] == "tiny"
        assert ds.kinetic_energy.attrs["units"] == "J"
    ke = [ds.kinetic_energy.values[-1] for ds in local.values()]
    assert len(set(ke)) == 8  # the replicas' seeds jitter the markers differently

    for store, batch_size in ((local_store, 1), (dask_store, 2)):
        manifest = json.loads(store.manifest_path.read_text())
        assert [r["id"] for r in manifest["runs"]] == [r.id for r in runs]
        assert (store.directory / "campaign.toml").read_text() == path.read_text()
        for r in runs:
            s = store.status(r.id)
            assert (s.state, s.attempts, s.error, s.device, s.markers, s.batch_size) == \
                   ("done", 1, None, "cpu", 1134, batch_size)
            assert s.steps > 0 and s.simulated_time == 0.02 and s.versions["warp"] and s.host
            assert json.loads((store.run_dir(r.id) / "config.json").read_text())["seed"] == r.seed


def test_a_batched_campaign_gives_the_results_of_its_runs_one_by_one(tiny, tmp_path):
    """Replicas that share a batch are independent runs: the same samples, bit for bit, as run alone."""
    path = tiny(replicas=4)
    _, alone, runs = run(path, tmp_path / "alone", lambda: LocalExecutor(device="cpu"))
    outcome, batched, _ = run(path, tmp_path / "batched", lambda: LocalExecutor(device="cpu"), batch_markers=10**6)
    assert (outcome.done, outcome.computed) == (4, 4)
    one, together = datasets(alone, runs), datasets(batched, runs)
    for r in runs:
        a, b = one[r.id], together[r.id]
        assert set(a.variables) == set(b.variables)
        for name in a.variables:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        assert (a.attrs["batch_size"], b.attrs["batch_size"]) == (1, 4)
        batch_dependent = ("wall_time", "marker_evaluations_per_second", "batch_size", "batch_markers")
        assert {k: v for k, v in a.attrs.items() if k not in batch_dependent} \
            == {k: v for k, v in b.attrs.items() if k not in batch_dependent}
    statuses = [batched.status(r.id) for r in runs]
    assert [(s.state, s.attempts, s.markers, s.batch_size) for s in statuses] == [("done", 1, 1134, 4)] * 4
    assert len({s.wall_time for s in statuses}) == 1  # the batch's wall time
    assert [alone.status(r.id).batch_size for r in runs] == [1] * 4


def wait_for(predicate, timeout=120.0):
    start = time.monotonic()
    while not predicate():
        assert time.monotonic() - start < timeout, "timed out"
        time.sleep(0.05)


@pytest.mark.parametrize("batch_size", [1, 2])
def test_killed_manager_resumes_without_recomputing_or_partial_files(tiny, tmp_path, batch_size):
    path = tiny(replicas=8, end_time=0.5, sample_interval=0.25)
    root = tmp_path / "store"
    runs = expand(load_campaign(path))
    store = Store.for_campaign(root, "tiny")
    options = ("--root", str(root), "--device", "cpu", "--batch-markers", str(batch_size * 1134))
    manager = pinch("run", str(path), *options)
    wait_for(lambda: sum(store.has_result(r.id) for r in runs) >= 2)
    manager.send_signal(signal.SIGKILL)
    manager.wait()
    finished = {r.id: os.stat(store.result_path(r.id)) for r in runs if store.has_result(r.id)}
    assert 2 <= len(finished) < len(runs), "the manager finished before it was killed: make the runs longer"
    left = Counter(store.status(r.id).state for r in runs if r.id not in finished)
    interrupted = [r.id for r in runs if r.id not in finished and store.status(r.id).state == "running"]
    assert len(interrupted) <= batch_size and set(left) <= {"pending", "running"}  # at most the batch in flight

    again = pinch("run", str(path), *options)
    out, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert "stopped without releasing" in err
    assert "to run: " + ", ".join(f"{n} {state}" for state, n in sorted(left.items())) in err
    for r in runs:
        s = store.status(r.id)
        assert s.state == "done"
        assert s.attempts == (2 if r.id in interrupted else 1)
        with xr.open_dataset(store.result_path(r.id), engine="netcdf4") as ds:
            assert ds.time.values[-1] == 0.5
        assert not list(store.run_dir(r.id).glob("*.tmp-*"))
    for run_id, before in finished.items():  # nothing finished was recomputed
        after = os.stat(store.result_path(run_id))
        assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)


def two_run_batch(tiny, tmp_path):
    """A campaign of two runs long enough to be stopped mid-way (one batch), its uninterrupted results in
    a reference store, and the empty store to run it into: (path, runs, reference, root, store)."""
    path = tiny(replicas=2, end_time=2.0, sample_interval=0.5)
    runs = expand(load_campaign(path))
    _, reference, _ = run(path, tmp_path / "reference", lambda: LocalExecutor(device="cpu"), batch_markers=10**6)
    root = tmp_path / "store"
    return path, runs, reference, root, Store.for_campaign(root, "tiny")


def resume_as_the_reference(path, options, store, reference, runs):
    """pinch run again with ``options``: the batch resumes once from its checkpoint and stores exactly the
    results of the uninterrupted ``reference`` store."""
    again = pinch("run", str(path), *options)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    resumed, expected = datasets(store, runs), datasets(reference, runs)
    for r in runs:
        a, b = resumed[r.id], expected[r.id]
        for name in b.variables:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        assert (a.attrs["restarts"], b.attrs["restarts"], a.attrs["steps"]) == (1, 0, b.attrs["steps"])


def test_an_interrupted_batch_resumes_from_its_checkpoint_with_the_uninterrupted_results(tiny, tmp_path):
    """The manager is killed once its batch of two has written a checkpoint; the next pinch run
    resumes the batch from it (restarts = 1) and stores exactly the results of a run never
    interrupted; no checkpoint is left behind."""
    path, runs, reference, root, store = two_run_batch(tiny, tmp_path)
    checkpoint = store.checkpoint_path([r.id for r in runs])
    options = ("--root", str(root), "--device", "cpu", "--batch-markers", str(10**6), "--checkpoint-every", "1e-6")
    manager = pinch("run", str(path), *options)
    wait_for(checkpoint.exists)
    manager.send_signal(signal.SIGKILL)
    manager.wait()
    assert not any(store.has_result(r.id) for r in runs), "the batch finished before the kill: make the runs longer"
    table = status_table(store, store.manifest()["runs"])
    assert f"{checkpoint.name}: 2 runs (0 failed) at t = " in table and "of 2 s, step " in table

    resume_as_the_reference(path, options, store, reference, runs)
    for r in runs:
        s = store.status(r.id)
        assert (s.state, s.attempts, s.restarts) == ("done", 2, 1)
    assert not list(checkpoint.parent.iterdir())


def test_a_result_whose_status_was_not_written_counts_as_done(tiny, tmp_path):
    """A manager killed between renaming result.nc and writing status.json: the result is kept."""
    path = tiny(replicas=1)
    _, store, runs = run(path, tmp_path, lambda: LocalExecutor(device="cpu"))
    before = store.status(runs[0].id)
    stat = os.stat(store.result_path(runs[0].id))
    store.set_status(runs[0].id, type(before)(state="running", attempts=1))
    outcome, store, runs = run(path, tmp_path, lambda: LocalExecutor(device="cpu"))
    assert (outcome.done, outcome.computed) == (1, 0)
    after = store.status(runs[0].id)
    assert (after.state, after.attempts, after.steps, after.markers, after.simulated_time, after.versions) == \
           ("done", 1, before.steps, before.markers, before.simulated_time, before.versions)
    assert os.stat(store.result_path(runs[0].id)).st_mtime_ns == stat.st_mtime_ns


DIVERGING = """
control_interval = 2

[sweep]
base.time.fixed_time_step = [3.0e-3, 0.05]
"""


def test_a_diverging_run_is_not_retried_keeps_its_samples_and_the_rest_finish(tiny, tmp_path):
    """A run that diverges would diverge again (the solver is deterministic): one attempt per
    ``pinch run`` whatever --retries says, and its samples up to then in diverged.nc."""
    path = tiny(replicas=2, end_time=0.2, sample_interval=0.1, extra=DIVERGING)
    outcome, store, runs = run(path, tmp_path, lambda: LocalExecutor(device="cpu"), retries=1)
    assert (outcome.done, outcome.failed) == (2, 2)
    for r in runs:
        s = store.status(r.id)
        if r.parameters["base.time.fixed_time_step"] == 0.05:
            assert (s.state, s.attempts) == ("failed", 1)
            assert s.error.startswith("SimulationDiverged: simulation diverged at t = 0.1 s (step 2): CFL violated")
            assert s.steps == 2 and not store.has_result(r.id)
            with xr.open_dataset(store.diverged_path(r.id), engine="netcdf4") as ds:
                assert ds.time.values.tolist() == [0.0]  # the failure came at the health check before t = 0.1
                assert (ds.attrs["run_id"], ds.attrs["diverged_step"], ds.attrs["steps"]) == (r.id, 2, 2)
                assert ds.attrs["diverged_time"] == pytest.approx(0.1)
                assert ds.attrs["diverged_cause"].startswith("CFL violated")
        else:
            assert (s.state, s.attempts, s.error) == ("done", 1, None)
            assert not store.diverged_path(r.id).exists()
    outcome, store, runs = run(path, tmp_path, lambda: LocalExecutor(device="cpu"), retries=0)
    assert (outcome.done, outcome.failed, outcome.computed) == (2, 2, 0)  # failed runs are run again, done ones kept
    assert sorted(store.status(r.id).attempts for r in runs) == [1, 1, 2, 2]


LIGHT_SPHERES = """
[campaign]
name = "light_spheres"
replicas = 2
seed = 7

[base]
domain = "pipe"
radius = 1.0e-3
reynolds = 5.0
markers_per_body_radius = 2
length_in_body_radii = 8

[base.body]
shape = "sphere"
radius_ratio = 0.25

[base.time]
end_time = 0.01
sample_interval = 0.005
control_interval = 2

[placement]
bodies = 1

[sweep]
base.body.density_ratio = [1.0, 1.0e-3]
"""


def test_a_replica_that_diverges_fails_alone_and_its_batch_mates_finish(tmp_path):
    """A sphere 1000 times lighter than the fluid blows up in its first steps; the sweep changes only the
    bodies, so all four runs share one batch, and the two light ones fail in it, keeping their
    samples, without a retry."""
    path = tmp_path / "light.toml"
    path.write_text(LIGHT_SPHERES)
    outcome, store, runs = run(path, tmp_path, lambda: LocalExecutor(device="cpu"), retries=1, batch_markers=10**6)
    assert (outcome.done, outcome.failed) == (2, 2)
    for r in runs:
        s = store.status(r.id)
        if r.parameters["base.body.density_ratio"] == 1.0:
            assert (s.state, s.attempts, s.error, s.batch_size) == ("done", 1, None, 4)
            assert store.has_result(r.id) and s.simulated_time == 0.01
        else:
            assert (s.state, s.attempts, s.batch_size) == ("failed", 1, 4)
            assert s.error.startswith("SimulationDiverged: simulation diverged at t = ")
            assert 0 < s.steps and 0 < s.simulated_time < 0.01 and not store.has_result(r.id)
            with xr.open_dataset(store.diverged_path(r.id), engine="netcdf4") as ds:
                assert ds.attrs["diverged_step"] == s.steps and ds.time.values[-1] < s.simulated_time


def test_a_killed_worker_fails_the_attempt_of_its_batch_and_the_retry_succeeds(tiny, tmp_path, monkeypatch):
    monkeypatch.setenv(DIE_FLAG, str(tmp_path / "died"))
    path = tiny(replicas=2)
    factory = lambda: DaskExecutor(cpu_workers=1, task=die_once)  # noqa: E731
    outcome, store, runs = run(path, tmp_path, factory, retries=0, batch_markers=10**6)
    assert outcome.failed == 2  # both runs of the batch the worker died in
    for r in runs:
        s = store.status(r.id)
        assert (s.state, s.attempts) == ("failed", 1)
        assert s.error.startswith("worker lost: KilledWorker")
    outcome, store, runs = run(path, tmp_path, factory, retries=0, batch_markers=10**6)
    assert outcome.done == 2
    for r in runs:
        s = store.status(r.id)
        assert (s.state, s.attempts, s.error, s.batch_size) == ("done", 2, None, 2)


def test_a_batch_whose_worker_died_resumes_from_its_checkpoint_on_the_retry(tiny, tmp_path, monkeypatch):
    """A worker killed just after its batch's first checkpoint (a pre-empted node) fails the whole
    batch; the checkpoint is kept, the retry forms the same batch and resumes from it (restarts 1),
    and the results equal an uninterrupted run's bit for bit."""
    monkeypatch.setenv(DIE_FLAG, str(tmp_path / "died"))
    path = tiny(replicas=2, end_time=0.1, sample_interval=0.05)
    _, reference, runs = run(path, tmp_path / "reference", lambda: LocalExecutor(device="cpu"), batch_markers=10**6)
    factory = lambda: DaskExecutor(cpu_workers=1, task=die_after_first_checkpoint)  # noqa: E731
    outcome, store, _ = run(path, tmp_path / "store", factory, retries=1, batch_markers=10**6, checkpoint_interval=1e-6)
    assert (tmp_path / "died").exists() and outcome.done == 2
    resumed, expected = datasets(store, runs), datasets(reference, runs)
    for r in runs:
        s = store.status(r.id)
        assert (s.state, s.attempts, s.restarts) == ("done", 2, 1)
        for name in expected[r.id].variables:
            np.testing.assert_array_equal(resumed[r.id][name].values, expected[r.id][name].values, err_msg=name)
    assert not list(store.directory.glob("checkpoints/*"))


def test_a_second_manager_refuses_while_the_first_drives_the_campaign(tiny, tmp_path):
    path = tiny(replicas=4, end_time=0.5, sample_interval=0.25)
    root = tmp_path / "store"
    runs = expand(load_campaign(path))
    store = Store.for_campaign(root, "tiny")
    first = pinch("run", str(path), "--root", str(root), "--device", "cpu")
    try:
        wait_for(lambda: store.run_dir(runs[0].id).exists() and store.status(runs[0].id).state == "running")
        second = pinch("run", str(path), "--root", str(root), "--device", "cpu")
        out, err = second.communicate(timeout=120)
        assert second.returncode == 2
        assert f"pinch: error: {store.directory} is being driven by another pinch manager (pid {first.pid} on host" in err
        assert first.poll() is None
    finally:
        first.kill()
        first.wait()


def test_another_scale_rewrites_the_manifest_and_reuses_finished_runs(tiny, tmp_path):
    path = tiny(replicas=4, extra="\n[scale.ci]\ncampaign.replicas = 1\n")
    notes = []
    campaign = load_campaign(path, "ci")
    store = Store.for_campaign(tmp_path, "tiny")
    factory = lambda: LocalExecutor(device="cpu")  # noqa: E731
    assert run_campaign(campaign, expand(campaign), store, factory, say=notes.append).computed == 1
    assert store.manifest()["scale"] == "ci" and len(store.manifest()["runs"]) == 1
    campaign = load_campaign(path)
    outcome = run_campaign(campaign, expand(campaign), store, factory, say=notes.append)
    assert (outcome.done, outcome.computed) == (4, 3)  # replica 0 is the same run at both scales
    assert store.manifest()["scale"] is None and len(store.manifest()["runs"]) == 4
    assert any("now lists this expansion (4 runs, scale none, was ci)" in n for n in notes)


def test_runs_go_to_a_cluster_someone_else_started(tiny, tmp_path):
    from distributed import LocalCluster

    from ensemble.cli import main

    path = tiny(replicas=2)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert main(["run", str(path), "--root", str(tmp_path), "--scheduler", cluster.scheduler_address]) == 0
    store = Store.for_campaign(tmp_path, "tiny")
    for r in expand(load_campaign(path)):
        s = store.status(r.id)
        assert (s.state, s.device) == ("done", "cpu")  # no $PINCH_DEVICE there: the worker's first GPU, else its CPU


def test_a_deadline_stops_the_batch_at_a_checkpoint_and_the_next_run_finishes_it_exactly(tiny, tmp_path):
    """pinch run --stop-after: the running batch writes its checkpoint at the first health check past
    the deadline and stops, its runs pending (exit status 75); no batch starts after it; the next
    pinch run resumes the batch (restarts = 1) and stores exactly the results of a run never stopped."""
    path, runs, reference, root, store = two_run_batch(tiny, tmp_path)
    options = ("--root", str(root), "--device", "cpu", "--batch-markers", str(10**6))
    stopped = pinch("run", str(path), *options, "--stop-after", "3", "--checkpoint-every", "1e9")
    out, err = stopped.communicate(timeout=300)
    assert stopped.returncode == 75, err
    assert "2 runs pending at the deadline" in out
    assert not any(store.has_result(r.id) for r in runs), "the batch finished before the deadline: make the runs longer"
    assert {store.status(r.id).state for r in runs} == {"pending"}
    assert store.checkpoint_path([r.id for r in runs]).exists()

    outcome, _, _ = run(path, root, lambda: LocalExecutor(device="cpu"), batch_markers=10**6,
                        checkpoint_interval=1e9, stop_at=time.time() - 1.0)
    assert (outcome.done, outcome.computed, outcome.pending) == (0, 0, 2), "past the deadline no batch starts"

    resume_as_the_reference(path, options, store, reference, runs)
    bad = pinch("run", str(path), *options, "--stop-after", "10", "--checkpoint-every", "0")
    _, err = bad.communicate(timeout=120)
    assert bad.returncode != 0 and "--stop-after needs checkpoints" in err


def test_runs_with_a_later_end_time_go_on_from_the_kept_final_state(tmp_path):
    """A batch of two runs to 0.5 s kept its final state (keep_final_state; pinch status lists it); the
    same campaign to 1 s goes on from it (status continued_from = 0.5) and stores exactly the results
    of runs to 1 s from the start; the shorter runs' results stay. A campaign that changes more than
    the end time (here the sample interval) starts afresh."""
    from .conftest import tiny_campaign

    for folder in ("short", "long", "other"):
        (tmp_path / folder).mkdir()
    short = tiny_campaign(tmp_path / "short", replicas=2, end_time=0.5, sample_interval=0.25)
    longer = tiny_campaign(tmp_path / "long", replicas=2, end_time=1.0, sample_interval=0.25)
    local = lambda: LocalExecutor(device="cpu")  # noqa: E731
    _, reference, expected_runs = run(longer, tmp_path / "reference", local, batch_markers=10**6)
    root = tmp_path / "store"
    first, store, short_runs = run(short, root, local, batch_markers=10**6, checkpoint_interval=600.0,
                                   keep_final_state=True)
    assert first.done == 2 and len(list((store.directory / "final").glob("*.npz"))) == 1
    table = status_table(store, store.manifest()["runs"]).splitlines()
    kept = table.index("kept final states (the same runs given a later end time go on from them):")
    assert table[kept + 1].startswith("  batch-") and ": 2 runs (0 failed) at t = 0.5 s, step " in table[kept + 1]
    second, _, runs = run(longer, root, local, batch_markers=10**6, checkpoint_interval=600.0)
    assert second.done == second.computed == 2 and [r.id for r in runs] == [r.id for r in expected_runs]
    went_on, expected = datasets(store, runs), datasets(reference, runs)
    for r in runs:
        assert store.status(r.id).continued_from == pytest.approx(0.5)
        for name in expected[r.id].variables:
            np.testing.assert_array_equal(went_on[r.id][name].values, expected[r.id][name].values, err_msg=name)
        assert went_on[r.id].attrs["steps"] == expected[r.id].attrs["steps"]
    assert all(store.has_result(r.id) for r in short_runs)
    other = tiny_campaign(tmp_path / "other", replicas=2, end_time=1.0, sample_interval=0.5)
    _, _, other_runs = run(other, root, local, batch_markers=10**6, checkpoint_interval=600.0)
    assert all(store.status(r.id).continued_from is None for r in other_runs)
