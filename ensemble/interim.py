"""Runs in progress as datasets: each checkpointed run's samples so far, written as its interim.nc.

A campaign of long runs can then be collected and reported while it runs (``pinch collect
--in-progress``, ``pinch report --in-progress``). interim.nc holds what the batch's last checkpoint
holds, so it lags the run by up to one checkpoint interval; a run's result.nc, once written,
replaces it (``Store.write_result`` deletes it).
"""

from __future__ import annotations

from .store import Store, config_key


def write_interim_results(store: Store) -> dict[str, float] | None:
    """For every run of the store's manifest that is not done and whose batch has a checkpoint,
    writes its samples so far as runs/<id>/interim.nc; deletes the interim.nc of the others
    (finished, failed, or no longer checkpointed), so none outlives what it shows. Returns the
    time of the last sample [s] of each run written; ``None``, touching nothing, for a store that
    has never checkpointed (no checkpoints/, as in the run data a report keeps), whose interim.nc
    are all there is of its runs in progress."""
    from solver import SimulationDiverged, checkpoint_datasets

    if not (store.directory / "checkpoints").is_dir():
        return None

    manifest = store.manifest()
    runs = manifest["runs"]
    wanted = {entry["id"]: entry for entry in runs if not store.has_result(entry["id"])}
    ids = store.run_ids_by_config(list(wanted.values()))
    written = {}
    for path in sorted((store.directory / "checkpoints").glob("batch-*.npz")):
        for dataset in checkpoint_datasets(path):
            if isinstance(dataset, SimulationDiverged):
                continue
            run_id = ids.get(config_key(dataset.attrs["config_json"]))
            if run_id is None:
                continue
            entry = wanted[run_id]
            attrs = {"run_id": run_id, "campaign": manifest.get("campaign", store.directory.name),
                     "replica": entry.get("replica"), "seed": entry.get("seed")}
            store.write_interim(run_id, dataset, attrs)
            written[run_id] = float(dataset.time.values[-1])
    for entry in runs:
        if entry["id"] not in written:
            store.interim_path(entry["id"]).unlink(missing_ok=True)
    return written
