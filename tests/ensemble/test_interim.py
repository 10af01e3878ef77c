"""A campaign in progress collected and reported: the checkpointed runs' samples so far (interim.nc)
beside the finished runs' results, with the runs in progress marked and never left stale."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from analysis import collect
from ensemble.cli import main
from ensemble.expand import expand
from ensemble.interim import write_interim_results
from ensemble.manager import manifest
from ensemble.schema import load_campaign
from ensemble.store import RunStatus, Store
from solver import BatchedSimulation

from .conftest import REPO


@pytest.fixture(scope="module")
def half_done(tmp_path_factory):
    """The cylinder's ci scale swept over two release positions, run as one batch on the CPU and
    checkpointed at its second of three samples; the second run's result is then stored as done.
    Returns the store, the runs and the datasets the batch returned at its end."""
    tmp = tmp_path_factory.mktemp("interim")
    text = (REPO / "campaigns" / "cylinder_2d.toml").read_text(encoding="utf-8")
    one_release = "[scale.ci]\nbase.markers_across = 16\nbase.length_in_body_radii = 16\n"
    assert one_release in text
    path = tmp / "cylinder_2d.toml"
    path.write_text(text.replace("sweep.placement.lateral_position = [0.4]\n",
                                 "sweep.placement.lateral_position = [0.3, 0.4]\n", 1), encoding="utf-8")
    campaign = load_campaign(path, scale="ci")
    runs = expand(campaign)
    assert len(runs) == 2
    store = Store.for_campaign(tmp / "store", campaign.name)
    store.prepare(campaign.text, manifest(campaign, runs), {r.id: r.config.to_json(indent=2, sort_keys=True) for r in runs})
    checkpoint = store.checkpoint_path([r.id for r in runs])

    def checkpoint_at_second_sample(simulation):
        if simulation.samples_taken == 2:
            simulation.save_checkpoint(checkpoint, wall_time=1.5)

    simulation = BatchedSimulation([r.config for r in runs], device="cpu")
    datasets = simulation.run(observer=checkpoint_at_second_sample)
    assert all(len(ds.time) == 3 for ds in datasets)
    store.write_result(runs[1].id, datasets[1], {"run_id": runs[1].id, "campaign": campaign.name,
                                                 "replica": runs[1].replica, "seed": runs[1].seed})
    store.set_status(runs[1].id, RunStatus(state="done", wall_time=2.0, simulated_time=float(datasets[1].time[-1])))
    store.set_status(runs[0].id, RunStatus(state="running"))
    return store, runs, datasets


def test_interim_results_hold_the_checkpointed_samples_and_the_collection_marks_them(half_done):
    store, runs, datasets = half_done
    finished_only = collect(store.directory)
    assert list(finished_only["run_id"].values) == [runs[1].id] and finished_only.attrs["missing_runs"] == runs[0].id

    written = write_interim_results(store)
    assert written == {runs[0].id: pytest.approx(float(datasets[0].time[1]))}
    assert not store.interim_path(runs[1].id).exists(), "a finished run got an interim result"

    collection = collect(store.directory, in_progress=True)
    assert list(collection["run_id"].values) == [runs[0].id, runs[1].id]
    assert list(collection["in_progress"].values) == [1, 0]
    assert collection.attrs["runs_in_progress"] == 1 and collection.attrs["in_progress_runs"] == runs[0].id
    assert collection.attrs["runs_missing"] == 0
    lateral = collection["body_wall_distance"].isel(body=0)
    np.testing.assert_array_equal(lateral.isel(run=0).values[:2], datasets[0]["body_wall_distance"].values[:2, 0])
    assert np.isnan(lateral.isel(run=0).values[2]), "the run in progress shows a sample it has not reached"
    np.testing.assert_array_equal(lateral.isel(run=1).values, datasets[1]["body_wall_distance"].values[:, 0])
    assert collection["wall_time"].values[0] == 1.5
    assert collection["simulated_time"].values[0] == pytest.approx(float(datasets[0].time[1]))
    assert collection["fluid_markers"].values[0] == datasets[0].attrs["fluid_markers"]
    assert collection["boundary_markers"].values[0] == datasets[0].attrs["boundary_markers"]


def test_the_cli_reports_a_campaign_in_progress_and_names_its_runs_in_progress(half_done, tmp_path):
    store, runs, datasets = half_done
    out = tmp_path / "report"
    assert main(["report", str(store.directory), "--in-progress", "-o", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["provenance"]["in_progress_runs"] == [runs[0].id]
    assert metrics["provenance"]["runs_collected"] == 2
    t_star = float(datasets[0].time[1]) * datasets[0].attrs["mean_velocity"] / datasets[0].attrs["width"]
    assert metrics["notes"][0].startswith(f"runs still in progress, collected to their last checkpoint: {runs[0].id} "
                                          f"to t* = {t_star:.3g} of 0.02")
    assert main(["collect", str(store.directory), "--in-progress", "-o", str(tmp_path / "c.nc")]) == 0
    kept = out / "data"
    assert sorted(p.name for p in (kept / "runs" / runs[0].id).iterdir()) == ["config.json", "interim.nc", "status.json"]
    assert not (kept / "checkpoints").exists()
    again = tmp_path / "again"
    assert main(["report", str(kept), "--in-progress", "-o", str(again)]) == 0, "the kept data lost its run in progress"
    rebuilt = json.loads((again / "metrics.json").read_text())
    assert {k: v for k, v in rebuilt.items() if k != "provenance"} == {k: v for k, v in metrics.items() if k != "provenance"}
    assert rebuilt["provenance"]["in_progress_runs"] == [runs[0].id]


def test_no_interim_result_outlives_its_checkpoint(half_done):
    store, runs, _ = half_done
    write_interim_results(store)
    assert store.interim_path(runs[0].id).exists()
    (checkpoint,) = (store.directory / "checkpoints").glob("*.npz")
    kept = checkpoint.read_bytes()
    checkpoint.unlink()
    try:
        assert write_interim_results(store) == {}
        assert not store.interim_path(runs[0].id).exists(), "an interim result outlived its checkpoint"
        collection = collect(store.directory, in_progress=True)
        assert list(collection["in_progress"].values) == [0] and collection.attrs["missing_runs"] == runs[0].id
    finally:
        checkpoint.write_bytes(kept)


def test_a_runs_result_replaces_its_interim_result(tmp_path):
    store = Store(tmp_path / "campaign")
    store.run_dir("abc").mkdir(parents=True)
    dataset = xr.Dataset({"step": ("time", np.arange(3))}, coords={"time": [0.0, 0.1, 0.2]})
    store.write_interim("abc", dataset.isel(time=slice(2)), {"in_progress": 1})
    assert store.interim_path("abc").exists()
    store.write_result("abc", dataset, {})
    assert store.has_result("abc") and not store.interim_path("abc").exists()
