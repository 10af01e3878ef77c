"""collect(): only finished runs, NaN padding of bodies and times, parameters as coordinates, netCDF4 round trip."""

import json

import numpy as np
import pytest
import xarray as xr

from analysis import collect, write_collection

from .synthetic import mean_velocity, migrating, run_dataset, write_campaign


@pytest.fixture()
def campaign(tmp_path):
    times = np.linspace(0.0, 4.0, 9)
    runs = []
    for i, bodies in enumerate([2, 5, 3]):
        sample = times if i != 1 else times[::2]          # run 1 samples half as often
        lateral, travel = migrating(sample, np.linspace(0.2, 0.8, bodies), 0.6, 1.0, mean_velocity())
        runs.append({"dataset": run_dataset(sample, lateral, travel, seed=i), "parameters": {"base.reynolds": 60.0 + i}})
    runs.append({"dataset": None, "state": "failed", "error": "SimulationDiverged: NaN at step 12"})
    runs.append({"dataset": None, "state": "running"})
    runs.append({"dataset": None, "state": "done"})         # done but its result.nc is gone
    return write_campaign(tmp_path, runs, parameters=["base.reynolds"], analysis={"bins": 12})


def test_collects_only_finished_runs_and_lists_the_rest(campaign):
    ds = collect(campaign)
    manifest = json.loads((campaign / "manifest.json").read_text())
    ids = [r["id"] for r in manifest["runs"]]
    assert list(ds["run_id"].values) == ids[:3]
    assert ds.attrs["runs_expected"] == 6 and ds.attrs["runs_collected"] == 3
    assert ds.attrs["failed_runs"] == ids[3]
    assert ds.attrs["missing_runs"].split() == ids[4:]
    assert "NaN at step 12" in json.loads(ds.attrs["run_errors_json"])[ids[3]]


def test_pads_bodies_and_times_with_nan(campaign):
    ds = collect(campaign)
    assert ds["body_radial_position"].dims == ("run", "body", "time")
    assert ds.sizes["body"] == 5 and list(ds["body_count"].values) == [2, 5, 3]
    assert np.isnan(ds["body_radial_position"].isel(run=0, body=slice(2, None))).all()
    assert np.isfinite(ds["body_radial_position"].isel(run=0, body=slice(0, 2))).all()
    assert list(ds["body_shape"].values[0]) == ["sphere", "sphere", "", "", ""]
    sampled = np.isfinite(ds["body_travel"].isel(run=1, body=0).values)
    assert sampled.tolist() == [True, False] * 4 + [True]


def test_parameters_and_physics_are_run_coordinates(campaign):
    ds = collect(campaign)
    assert ds["base.reynolds"].dims == ("run",) and list(ds["base.reynolds"].values) == [60.0, 61.0, 62.0]
    for name in ("replica", "seed", "run_id", "radius", "density", "viscosity", "mean_velocity", "reynolds_number"):
        assert name in ds.coords and ds[name].dims == ("run",)
    assert ds["radius"].attrs["units"] == "m"
    assert ds.attrs["Conventions"].startswith("CF")
    assert list(ds["wall_time"].values) == [3600.0] * 3


def test_netcdf_round_trip_and_lazy_collect_agree(campaign, tmp_path):
    eager = collect(campaign, lazy=False)
    path = write_collection(eager, tmp_path / "out" / "collection.nc")
    with xr.open_dataset(path, engine="netcdf4") as back:
        xr.testing.assert_allclose(back["body_radial_position"], eager["body_radial_position"])
        assert back.attrs["failed_runs"] == eager.attrs["failed_runs"]
        assert list(back["base.reynolds"].values) == [60.0, 61.0, 62.0]
    lazy = collect(campaign, lazy=True)
    assert lazy["body_travel"].chunks is not None
    xr.testing.assert_allclose(lazy["body_travel"].compute(), eager["body_travel"])


def test_errors_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match="manifest.json"):
        collect(tmp_path)
    empty = write_campaign(tmp_path, [{"dataset": None, "state": "failed"}])
    with pytest.raises(ValueError, match="no finished runs"):
        collect(empty)


def test_analysis_reads_a_reopened_or_lazy_collection_alike(campaign, tmp_path):
    from analysis import equilibrium, radial_distribution

    eager = collect(campaign, lazy=False)
    options = dict(sections_at=[0.0, 1e-4], times=[2.0], bins=8, resamples=200)
    expected = radial_distribution(eager, **options)
    with xr.open_dataset(write_collection(eager, tmp_path / "c.nc"), engine="netcdf4") as reopened:
        xr.testing.assert_allclose(radial_distribution(reopened, **options)["density"], expected["density"])
    lazy = collect(campaign, lazy=True)
    xr.testing.assert_allclose(radial_distribution(lazy, **options)["density"], expected["density"])
    assert equilibrium(lazy, resamples=200).annuli[0].position == pytest.approx(
        equilibrium(eager, resamples=200).annuli[0].position)


def test_runs_that_diverged_enter_only_on_request_flagged_and_still_failed(tmp_path):
    times = np.linspace(0.0, 4.0, 9)
    lateral, travel = migrating(times, np.array([0.3]), 0.6, 1.0, mean_velocity())
    early = times[:5]
    broken = run_dataset(early, lateral[:5], travel[:5], seed=7)
    store = write_campaign(tmp_path, [{"dataset": run_dataset(times, lateral, travel, seed=1)},
                                      {"dataset": None, "diverged": broken, "state": "failed",
                                       "error": "SimulationDiverged: non-finite density at step 40"}])
    ids = [r["id"] for r in json.loads((store / "manifest.json").read_text())["runs"]]
    assert list(collect(store)["run_id"].values) == ids[:1]
    ds = collect(store, diverged=True)
    assert list(ds["run_id"].values) == ids
    assert list(ds["diverged"].values) == [0, 1]
    assert ds.attrs["diverged_runs"] == ids[1] and ds.attrs["runs_diverged"] == 1
    assert ds.attrs["failed_runs"] == ids[1]
    assert "step 40" in json.loads(ds.attrs["run_errors_json"])[ids[1]]
    samples = ds["body_radial_position"].sel(run=ds["run_id"] == ids[1]).squeeze()
    assert np.isfinite(samples.values[:5]).all() and np.isnan(samples.values[5:]).all()


def test_strings_of_every_run_survive_the_netcdf_round_trip(tmp_path):
    """The solver writes body_motion as fixed-width strings, so the first run's file says 4 characters
    ("free"); the collection written from it must still hold the second run's "no_rotation" whole."""
    times = np.linspace(0.0, 1.0, 3)
    runs = []
    for i, motion in enumerate(["free", "no_rotation"]):
        lateral, travel = migrating(times, np.array([0.62]), 0.6, 1.0, mean_velocity())
        ds = run_dataset(times, lateral, travel, seed=i)
        runs.append({"dataset": ds.assign(body_motion=("body", np.array([motion]))),
                     "parameters": {"base.body.motion": motion}})
    campaign = write_campaign(tmp_path, runs, parameters=["base.body.motion"])
    collected = collect(campaign)
    assert collected["body_motion"].values.tolist() == [["free"], ["no_rotation"]]
    path = write_collection(collected, tmp_path / "collection.nc")
    with xr.open_dataset(path, engine="netcdf4") as back:
        assert back["body_motion"].values.tolist() == [["free"], ["no_rotation"]]
        assert back["body_shape"].values.tolist() == [["sphere"], ["sphere"]]
