"""Checkpoint files: a batch's whole state in one .npz, so that a run cut short resumes where it stopped.

A checkpoint holds every array the next step reads (the markers in their current, cell-sorted
order, the bodies' state and loads), the clock (time, step, time step), which replicas failed, and
the samples taken so far; restoring it and running on gives the results of an uninterrupted run
bit for bit. The file is written under a temporary name and renamed, so one that exists is whole.
Arrays are stored as plain .npy members and the metadata as a JSON string: nothing is pickled.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

#: Version of the layout below; a file of another version is refused.
FORMAT_VERSION = 1


class CheckpointMismatch(ValueError):
    """A checkpoint file that does not belong to the simulation it is loaded into."""


def write(path: str | Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """Writes ``meta`` (JSON-able) and ``arrays`` to ``path`` atomically (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps({**meta, "format": FORMAT_VERSION})), **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_meta(path: str | Path) -> dict:
    """The metadata of the checkpoint at ``path`` alone (its arrays are not read)."""
    with np.load(path, allow_pickle=False) as data:
        return json.loads(str(data["meta"]))


def read(path: str | Path, only: str | tuple[str, ...] = "") -> tuple[dict, dict[str, np.ndarray]]:
    """The metadata and arrays of the checkpoint at ``path`` (only those whose names start with
    ``only``, or with one of its prefixes: the others are not read); CheckpointMismatch if it is of
    another format."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        arrays = {name: data[name] for name in data.files if name != "meta" and name.startswith(only)}
    if meta.get("format") != FORMAT_VERSION:
        raise CheckpointMismatch(f"checkpoint {path}: format {meta.get('format')}, this solver reads format "
                                 f"{FORMAT_VERSION}; delete the file to start its runs afresh")
    return meta, arrays


def host_arrays(owner, names) -> dict[str, np.ndarray]:
    """Host copies of the device arrays ``owner.<name>`` for each of ``names``, in their current order."""
    return {name: getattr(owner, name).numpy() for name in names}


def assign_arrays(owner, names, arrays: dict[str, np.ndarray]) -> None:
    """Copies ``arrays[name]`` back into the device array ``owner.<name>`` for each of ``names``."""
    for name in names:
        getattr(owner, name).assign(arrays[name])


def prefixed(prefix: str, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``arrays`` with their names as "prefix.name" (one namespace per part of the state)."""
    return {f"{prefix}.{name}": value for name, value in arrays.items()}


def unprefixed(prefix: str, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays named "prefix.name", by name."""
    start = f"{prefix}."
    return {name[len(start):]: value for name, value in arrays.items() if name.startswith(start)}
