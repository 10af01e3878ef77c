"""The run store on disk (docs/data-format.md): one campaign directory, its manifest and its runs.

``<root>/<campaign>/campaign.toml, manifest.json, runs/<id>/config.json, status.json, result.nc``,
and ``checkpoints/<batch>.npz`` for batches in progress (solver.checkpoint), whose runs' samples so
far ``pinch collect --in-progress`` writes as ``runs/<id>/interim.nc``; a run that diverged keeps
its samples up to the divergence as ``runs/<id>/diverged.nc``. With ``pinch run --keep-final-state``
a finished batch keeps its state as ``final/<batch>.npz``, named for its runs without their end
times, so the same runs with a later end time go on from it.
Every file is written under a temporary name and renamed into place, so a file that exists is
complete; result.nc exists only for a finished run. Runs are keyed by the hash of their config,
so the directory keeps every run ever expanded into it and the manifest lists the runs of the
latest expansion (an expansion that comes back, e.g. another ``--scale`` and back, finds its
results again).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

STATES = ("pending", "running", "done", "failed")
ROOT_VARIABLE = "PINCH_RUNS"
DEFAULT_ROOT = "runs"


def default_root() -> Path:
    """The store root: $PINCH_RUNS, else ./runs."""
    return Path(os.environ.get(ROOT_VARIABLE) or DEFAULT_ROOT)


@dataclass
class RunStatus:
    """status.json of one run (docs/data-format.md). Times in seconds; ``updated`` is UTC ISO 8601;
    ``batch_size``: runs in the batch of the last attempt (its wall_time is the batch's); ``restarts``:
    how often that attempt resumed from a checkpoint; ``continued_from``: the simulated time of the
    kept final state of the same run with an earlier end time that it went on from (None: none)."""

    state: str = "pending"
    attempts: int = 0
    error: str | None = None
    wall_time: float | None = None
    simulated_time: float | None = None
    markers: int | None = None
    steps: int | None = None
    device: str | None = None
    device_name: str | None = None
    host: str | None = None
    versions: dict[str, str | None] = field(default_factory=dict)
    git_commit: str | None = None
    batch_size: int | None = None
    restarts: int | None = None
    continued_from: float | None = None
    updated: str | None = None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "RunStatus":
        known = {k: v for k, v in data.items() if k in cls.__dataclass_fields__}
        return cls(**known)


def write_atomic(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through a temporary file in the same directory and a rename."""
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _json(data: Any) -> bytes:
    """Indented JSON; numpy scalars (as read back from netCDF attributes) become Python numbers."""
    return (json.dumps(data, indent=2, default=lambda o: o.item()) + "\n").encode("utf-8")


def netcdf_attrs(attrs: dict[str, Any]) -> dict[str, Any]:
    """Attributes netCDF can store: booleans become 0/1, None values are left out."""
    out = {}
    for key, value in attrs.items():
        if value is None:
            continue
        out[key] = int(value) if isinstance(value, bool) else value
    return out


class Store:
    """One campaign's directory in the run store."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)

    @classmethod
    def for_campaign(cls, root: str | Path, name: str) -> "Store":
        return cls(Path(root) / name)

    @property
    def manifest_path(self) -> Path:
        return self.directory / "manifest.json"

    def run_dir(self, run_id: str) -> Path:
        return self.directory / "runs" / run_id

    def result_path(self, run_id: str) -> Path:
        return self.run_dir(run_id) / "result.nc"

    def checkpoint_path(self, run_ids: list[str]) -> Path:
        """The checkpoint file of the batch of ``run_ids`` (in order): the same batch formed again
        after an interruption finds it."""
        digest = hashlib.sha1("\n".join(run_ids).encode("utf-8")).hexdigest()[:16]
        return self.directory / "checkpoints" / f"batch-{digest}.npz"

    def final_state_path(self, continuation_keys: list[str]) -> Path:
        """The final-state file of the batch whose runs have ``continuation_keys`` (solver.continuation_key,
        in order): the same runs with another end time find it."""
        digest = hashlib.sha1("\n".join(continuation_keys).encode("utf-8")).hexdigest()[:16]
        return self.directory / "final" / f"batch-{digest}.npz"

    def remove_checkpoints(self) -> int:
        """Deletes every checkpoint (once the campaign is done, none can be resumed); returns how many."""
        left = list((self.directory / "checkpoints").glob("*.npz*"))
        for path in left:
            path.unlink(missing_ok=True)
        return len(left)

    # ------------------------------------------------------------ the expansion
    def prepare(self, campaign_text: str, manifest: dict[str, Any], configs: dict[str, str]) -> dict[str, Any] | None:
        """Writes campaign.toml, manifest.json, and each new run's config.json and pending status.

        configs: run id -> config JSON. Returns the manifest this one replaces (None if new or equal).
        """
        (self.directory / "runs").mkdir(parents=True, exist_ok=True)
        previous = self.manifest() if self.manifest_path.exists() else None
        write_atomic(self.directory / "campaign.toml", campaign_text.encode("utf-8"))
        write_atomic(self.manifest_path, _json(manifest))
        for run_id, config_json in configs.items():
            run_dir = self.run_dir(run_id)
            run_dir.mkdir(exist_ok=True)
            if not (run_dir / "config.json").exists():
                write_atomic(run_dir / "config.json", (config_json + "\n").encode("utf-8"))
            if not (run_dir / "status.json").exists():
                self.set_status(run_id, RunStatus())
        return previous if previous is not None and previous != manifest else None

    def manifest(self) -> dict[str, Any]:
        return json.loads(self.manifest_path.read_text(encoding="utf-8"))

    # ------------------------------------------------------------ status
    def status(self, run_id: str) -> RunStatus:
        path = self.run_dir(run_id) / "status.json"
        if not path.exists():
            return RunStatus()
        return RunStatus.from_dict(json.loads(path.read_text(encoding="utf-8")))

    def set_status(self, run_id: str, status: RunStatus) -> None:
        status.updated = datetime.now(timezone.utc).isoformat(timespec="seconds")
        write_atomic(self.run_dir(run_id) / "status.json", _json(asdict(status)))

    # ------------------------------------------------------------ results
    def has_result(self, run_id: str) -> bool:
        return self.result_path(run_id).exists()

    def run_ids_by_config(self, runs: list[dict]) -> dict[str, str]:
        """Run id of each config of ``runs`` (manifest entries) in the store, keyed by ``config_key``."""
        found = {}
        for entry in runs:
            path = self.run_dir(entry["id"]) / "config.json"
            if path.exists():
                found[config_key(path.read_text(encoding="utf-8"))] = entry["id"]
        return found

    def interim_path(self, run_id: str) -> Path:
        return self.run_dir(run_id) / "interim.nc"

    def diverged_path(self, run_id: str) -> Path:
        return self.run_dir(run_id) / "diverged.nc"

    def write_result(self, run_id: str, dataset, attrs: dict[str, Any]) -> None:
        """Writes the run's dataset as netCDF4 with ``attrs`` added, under a temporary name then
        renamed, and deletes its interim.nc and diverged.nc (the samples of earlier attempts)."""
        _write_netcdf(self.result_path(run_id), dataset, attrs)
        self.interim_path(run_id).unlink(missing_ok=True)
        self.diverged_path(run_id).unlink(missing_ok=True)

    def write_diverged(self, run_id: str, dataset, attrs: dict[str, Any]) -> None:
        """Writes the samples of a run that diverged, up to the divergence, as diverged.nc (never
        collected as a result: the run stays failed), and deletes its interim.nc."""
        _write_netcdf(self.diverged_path(run_id), dataset, attrs)
        self.interim_path(run_id).unlink(missing_ok=True)

    def write_interim(self, run_id: str, dataset, attrs: dict[str, Any]) -> None:
        """Writes the samples so far of a run in progress (solver.checkpoint_datasets) as interim.nc."""
        _write_netcdf(self.interim_path(run_id), dataset, attrs)

    def result_attrs(self, run_id: str) -> dict[str, Any]:
        """The global attributes and last sample time of a stored result (for repairing its status)."""
        import xarray as xr

        with xr.open_dataset(self.result_path(run_id), engine="netcdf4") as ds:
            return {**ds.attrs, "simulated_time": float(ds.time.values[-1])}

    def remove_temporaries(self, run_id: str) -> int:
        """Deletes half-written files left in a run's directory by a killed manager; returns how many."""
        run_dir = self.run_dir(run_id)
        left = list(run_dir.glob("*.tmp-*")) if run_dir.exists() else []
        for path in left:
            path.unlink(missing_ok=True)
        return len(left)


def config_key(config_json: str) -> str:
    """A config's JSON in one canonical form (sorted keys), to find a run by its config."""
    return json.dumps(json.loads(config_json), sort_keys=True)


def _write_netcdf(final: Path, dataset, attrs: dict[str, Any]) -> None:
    """``dataset`` with ``attrs`` added as netCDF4 at ``final``, written under a temporary name and renamed."""
    ds = dataset.copy()
    ds.attrs = netcdf_attrs({**dataset.attrs, **attrs})
    for variable in ds.variables.values():
        variable.attrs = netcdf_attrs(variable.attrs)
    tmp = final.with_name(f"{final.name}.tmp-{os.getpid()}")
    ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, final)
