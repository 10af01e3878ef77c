"""The run store's files and the manager lock."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import xarray as xr

from ensemble.lock import LockHeld, ManagerLock
from ensemble.store import RunStatus, Store, default_root, netcdf_attrs


def test_status_round_trips_with_the_documented_keys(tmp_path):
    store = Store(tmp_path)
    store.run_dir("abc").mkdir(parents=True)
    store.set_status("abc", RunStatus(state="failed", attempts=3, error="SimulationDiverged: boom", versions={"pinch": "0.1.0"}))
    data = json.loads((store.run_dir("abc") / "status.json").read_text())
    assert list(data) == ["state", "attempts", "error", "wall_time", "simulated_time", "markers", "steps", "device",
                          "device_name", "host", "versions", "git_commit", "batch_size", "restarts", "continued_from", "updated"]
    s = store.status("abc")
    assert (s.state, s.attempts, s.error) == ("failed", 3, "SimulationDiverged: boom")
    assert s.updated.endswith("+00:00")
    assert not list(store.run_dir("abc").glob("*.tmp-*"))


def test_result_is_netcdf4_with_attributes_made_storable(tmp_path):
    store = Store(tmp_path)
    store.run_dir("r1").mkdir(parents=True)
    ds = xr.Dataset({"kinetic_energy": ("time", np.arange(3.0), {"units": "J", "long_name": "kinetic energy", "x": None})},
                    coords={"time": ("time", np.arange(3.0), {"units": "s"})}, attrs={"flag": True, "missing": None})
    store.write_result("r1", ds, {"run_id": "r1", "seed": 4000000000})
    assert store.has_result("r1") and not list(store.run_dir("r1").glob("*.tmp-*"))
    with xr.open_dataset(store.result_path("r1"), engine="netcdf4") as back:
        assert back.attrs["flag"] == 1 and "missing" not in back.attrs and back.attrs["seed"] == 4000000000
        assert back.kinetic_energy.attrs == {"units": "J", "long_name": "kinetic energy"}
    assert ds.attrs["flag"] is True  # the caller's dataset is left alone
    assert netcdf_attrs({"a": False, "b": None, "c": "x"}) == {"a": 0, "c": "x"}


def test_the_samples_of_a_diverged_attempt_go_when_a_later_one_finishes(tmp_path):
    store = Store(tmp_path)
    store.run_dir("r1").mkdir(parents=True)
    ds = xr.Dataset({"kinetic_energy": ("time", np.arange(2.0))}, coords={"time": np.arange(2.0)})
    store.write_interim("r1", ds, {})
    store.write_diverged("r1", ds, {"diverged_step": 7})
    assert store.diverged_path("r1").is_file() and not store.interim_path("r1").exists() and not store.has_result("r1")
    store.write_result("r1", ds, {})
    assert store.has_result("r1") and not store.diverged_path("r1").exists()


def test_temporaries_of_a_killed_writer_are_removed(tmp_path):
    store = Store(tmp_path)
    store.run_dir("r").mkdir(parents=True)
    (store.run_dir("r") / "result.nc.tmp-999").write_bytes(b"half a file")
    assert store.remove_temporaries("r") == 1 and not store.has_result("r")


def test_default_root_is_PINCH_RUNS_else_runs(monkeypatch):
    monkeypatch.setenv("PINCH_RUNS", "/data/pinch")
    assert str(default_root()) == "/data/pinch"
    monkeypatch.delenv("PINCH_RUNS")
    assert str(default_root()) == "runs"


def test_a_second_lock_refuses_and_names_the_holder(tmp_path):
    with ManagerLock(tmp_path) as first:
        assert first.stale is None
        with pytest.raises(LockHeld, match=f"another pinch manager \\(pid {os.getpid()} on host"):
            ManagerLock(tmp_path).__enter__()
    with ManagerLock(tmp_path) as again:  # released cleanly: not stale
        assert again.stale is None


def test_a_lock_left_by_a_dead_manager_is_stale(tmp_path):
    (tmp_path / "manager.lock").write_text(json.dumps({"pid": 123456, "host": "gone", "started": "yesterday"}))
    with ManagerLock(tmp_path) as lock:
        assert lock.stale == "pid 123456 on host gone, started yesterday"
