"""Where a report's numbers come from: campaign file, runs done and failed, versions, devices, device-hours,
and a copy of the run data itself beside the report, from which it can be rebuilt."""

from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import json
import platform
import shutil
from collections import Counter
from pathlib import Path

import xarray as xr

from analysis.collect import read_manifest, run_states

#: What of a run store a report keeps beside it (``data/``): enough for ``collect`` and ``provenance``, no checkpoints.
KEPT_CAMPAIGN_FILES = ("campaign.toml", "manifest.json")
KEPT_RUN_FILES = ("config.json", "status.json", "result.nc", "interim.nc", "diverged.nc")
REPORT_PACKAGES = ("pinch-sph", "numpy", "scipy", "pandas", "xarray", "matplotlib", "netCDF4", "dask")


def _version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def provenance(campaign_dir, collection: xr.Dataset) -> dict:
    """Provenance of a report on ``campaign_dir``: file hash, run counts and ids, errors, versions, devices, hours.

    Device-hours add up status.json ``wall_time`` of every run that has one (done or failed), a
    batched run's share being its batch's wall time over ``batch_size``; runs on a device named
    "cuda..." count as GPU-hours, the rest as CPU-hours.
    """
    campaign_dir = Path(campaign_dir)
    manifest = read_manifest(campaign_dir)
    states = run_states(campaign_dir, manifest)
    campaign_file = campaign_dir / "campaign.toml"
    hours = Counter()
    for status in states.values():
        wall = status.get("wall_time")
        if isinstance(wall, (int, float)):
            share = wall / max(1, int(status.get("batch_size") or 1))
            hours["gpu" if str(status.get("device", "")).startswith("cuda") else "cpu"] += share / 3600
    done = [rid for rid, s in states.items() if s.get("state") == "done" and s["has_result"]]
    run_versions = Counter(json.dumps(states[rid].get("versions"), sort_keys=True) for rid in done)
    return {
        "campaign": manifest.get("campaign", campaign_dir.name),
        "description": manifest.get("description", ""),
        "scale": manifest.get("scale", ""),
        "campaign_seed": manifest.get("seed"),
        "campaign_dir": str(campaign_dir.resolve()),
        "campaign_file": str(campaign_file) if campaign_file.is_file() else None,
        "campaign_file_sha256": hashlib.sha256(campaign_file.read_bytes()).hexdigest() if campaign_file.is_file() else None,
        "runs_expected": int(collection.attrs["runs_expected"]),
        "runs_collected": int(collection.attrs["runs_collected"]),
        "runs_failed": int(collection.attrs["runs_failed"]),
        "runs_missing": int(collection.attrs["runs_missing"]),
        "failed_runs": json.loads(collection.attrs["run_errors_json"]),
        "missing_runs": collection.attrs["missing_runs"].split(),
        "runs_in_progress": int(collection.attrs.get("runs_in_progress", 0)),
        "in_progress_runs": collection.attrs.get("in_progress_runs", "").split(),
        "runs_diverged": int(collection.attrs.get("runs_diverged", 0)),
        "diverged_runs": collection.attrs.get("diverged_runs", "").split(),
        "devices": dict(Counter(str(states[rid].get("device_name", "unknown")) for rid in done)),
        "hosts": dict(Counter(str(states[rid].get("host", "unknown")) for rid in done)),
        "gpu_hours": hours["gpu"],
        "cpu_hours": hours["cpu"],
        "git_commits": sorted({str(states[rid].get("git_commit")) for rid in done}),
        "run_versions": {key: count for key, count in run_versions.items()},
        "report_versions": {package: _version(package) for package in REPORT_PACKAGES} | {"python": platform.python_version()},
        "generated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def keep_run_data(campaign_dir, destination) -> Path:
    """Copy what the report on ``campaign_dir`` was built from into ``destination``, laid out as a run
    store (campaign.toml, manifest.json, each run's config, status and result or interim dataset;
    no checkpoints), so that ``pinch report DESTINATION`` rebuilds the report once the store is
    gone. A ``destination`` that is ``campaign_dir`` itself is left as it is. Returns ``destination``."""
    source, destination = Path(campaign_dir), Path(destination)
    if destination.exists() and destination.resolve() == source.resolve():
        return destination
    shutil.rmtree(destination, ignore_errors=True)
    (destination / "runs").mkdir(parents=True)
    for name in KEPT_CAMPAIGN_FILES:
        if (source / name).is_file():
            shutil.copy2(source / name, destination / name)
    for run in read_manifest(source)["runs"]:
        kept = [path for name in KEPT_RUN_FILES if (path := source / "runs" / run["id"] / name).is_file()]
        if kept:
            (destination / "runs" / run["id"]).mkdir()
            for path in kept:
                shutil.copy2(path, destination / "runs" / run["id"] / path.name)
    return destination
