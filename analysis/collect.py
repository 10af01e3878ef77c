"""Gather a campaign's finished runs into one xarray.Dataset (dims run, body, time) and write it as netCDF4.

The store layout and the run datasets are those of docs/data-format.md. Runs with different body
counts, profile bins or sample times are padded with NaN to the largest body count, the largest
profile-bin count and the union of sample times. A run is collected when its status is "done" and
its result.nc exists, on request a run in progress from its interim.nc (its samples up to its
batch's last checkpoint), and on request a run that diverged from its diverged.nc (its samples up to
the divergence, flagged and still listed as failed); the others are listed in the dataset's attributes.
"""

from __future__ import annotations

import datetime
import json
import os
from pathlib import Path

import numpy as np
import xarray as xr

LAZY_ABOVE_BYTES = 256 * 2**20
"""``collect(lazy=None)`` opens results lazily through dask when they add up to more than this."""

PHYSICAL_ATTRIBUTES = {
    "radius": ("m", "pipe radius R"),
    "width": ("m", "channel gap or duct side w"),
    "length": ("m", "periodic length along x"),
    "depth": ("m", "channel's periodic extent along z"),
    "density": ("kg m-3", "fluid density rho"),
    "viscosity": ("Pa s", "dynamic viscosity mu"),
    "mean_velocity": ("m s-1", "laminar mean velocity V under the body force"),
    "body_force_x": ("m s-2", "driving body acceleration at the start, the laminar one of mean_velocity"),
    "reynolds_number": ("1", "Reynolds number (pipe rho V 2R / mu, channel rho V w / mu)"),
}
RESULT_COUNTERS = {
    "fluid_markers": ("1", "fluid markers"),
    "boundary_markers": ("1", "wall and body BCE markers"),
    "marker_evaluations_per_second": ("s-1", "solver throughput"),
}
STATUS_FIELDS = {
    "wall_time": ("s", "wall-clock time of the run"),
    "simulated_time": ("s", "simulated time reached"),
    "attempts": ("1", "attempts the run took"),
    "device": (None, "device the run ran on"),
    "device_name": (None, "name of that device"),
    "host": (None, "host the run ran on"),
    "git_commit": (None, "git commit of pinch that ran it"),
    "versions": (None, "package versions of the run, JSON"),
}
STRING_FILL = ""


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None


def read_manifest(campaign_dir) -> dict:
    """The campaign's manifest.json as a dict; an error names what is missing."""
    path = Path(campaign_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: is {campaign_dir} a campaign directory "
                                "(campaign.toml, manifest.json, runs/, see docs/data-format.md)?")
    manifest = _read_json(path)
    if not isinstance(manifest.get("runs"), list):
        raise ValueError(f"{path}: 'runs' must be a list of runs (docs/data-format.md)")
    for i, run in enumerate(manifest["runs"]):
        if not isinstance(run, dict) or "id" not in run:
            raise ValueError(f"{path}: runs[{i}] must be an object with an 'id'")
    return manifest


def run_states(campaign_dir, manifest: dict) -> dict[str, dict]:
    """Each manifest run's status.json (``{"state": "missing"}`` when there is none), plus ``has_result``."""
    states = {}
    for run in manifest["runs"]:
        run_dir = Path(campaign_dir) / "runs" / run["id"]
        status_path = run_dir / "status.json"
        status = _read_json(status_path) if status_path.is_file() else {"state": "missing"}
        status["has_result"] = (run_dir / "result.nc").is_file()
        status["has_interim"] = (run_dir / "interim.nc").is_file()
        status["has_diverged"] = (run_dir / "diverged.nc").is_file()
        states[run["id"]] = status
    return states


def _union_times(time_arrays: list[np.ndarray]) -> np.ndarray:
    """Sorted union of the runs' sample times, merging times closer than 1e-9 of the largest."""
    first = time_arrays[0]
    if all(t.shape == first.shape and np.array_equal(t, first) for t in time_arrays):
        return first
    every = np.sort(np.concatenate(time_arrays))
    tolerance = 1e-9 * max(float(np.abs(every).max()), np.finfo(float).tiny)
    return every[np.concatenate([[True], np.diff(every) > tolerance])]


def _snap(times: np.ndarray, union: np.ndarray) -> np.ndarray:
    """Each time replaced by the nearest time of ``union`` (sorted)."""
    after = np.searchsorted(union, times).clip(0, len(union) - 1)
    before = (after - 1).clip(0)
    before_is_nearer = np.abs(union[before] - times) < np.abs(union[after] - times)
    return union[np.where(before_is_nearer, before, after)]


def _open(path: Path, lazy: bool) -> xr.Dataset:
    if lazy:
        return xr.open_dataset(path, engine="netcdf4", chunks={}, decode_times=False, decode_timedelta=False)
    with xr.open_dataset(path, engine="netcdf4", decode_times=False, decode_timedelta=False) as ds:
        return ds.load()


def _check_consistent(run_datasets: dict[str, xr.Dataset], result_paths: dict[str, Path]) -> tuple[str, str | None]:
    kinds = {rid: ds.attrs.get("domain_kind") for rid, ds in run_datasets.items()}
    if None in kinds.values():
        rid = next(r for r, k in kinds.items() if k is None)
        raise ValueError(f"{result_paths[rid]}: attribute domain_kind is missing (docs/data-format.md)")
    if len(set(kinds.values())) > 1:
        raise ValueError(f"runs of one campaign must share a domain kind; found {sorted(set(kinds.values()))} "
                         f"(for example {result_paths[next(iter(kinds))]})")
    lateral = {ds.attrs.get("lateral_variable") for ds in run_datasets.values() if "body" in ds.dims}
    if len(lateral) > 1:
        raise ValueError(f"runs of one campaign must share lateral_variable; found {sorted(map(str, lateral))}")
    kind = next(iter(kinds.values()))
    scale = "radius" if kind == "pipe" else "width"
    for rid, ds in run_datasets.items():
        needed = [n for n in (scale, "density", "viscosity", "mean_velocity") if n not in ds.attrs]
        if kind != "box" and needed:
            raise ValueError(f"{result_paths[rid]}: attributes {needed} are missing; a {kind} run must carry "
                             f"{scale}, density, viscosity and mean_velocity (docs/data-format.md)")
        if "body" in ds.dims and ds.attrs.get("lateral_variable") not in ds.variables:
            raise ValueError(f"{result_paths[rid]}: lateral_variable {ds.attrs.get('lateral_variable')!r} "
                             "does not name a variable of the run")
    return kind, (next(iter(lateral)) if lateral else None)


def _pad(ds: xr.Dataset, times: np.ndarray, bodies: int, profile_bins: int) -> xr.Dataset:
    """The run padded to the campaign's sample times, body count and profile bins (NaN, '' for strings)."""
    ds = ds.reset_coords([c for c in ("profile_coordinate",) if c in ds.coords])
    ds = ds.assign_coords(time=_snap(ds["time"].values, times))
    fill = {name: STRING_FILL for name, var in ds.data_vars.items() if var.dtype.kind in "OUS"}
    indexers = {"time": times}
    if "profile_bin" in ds.dims:
        indexers["profile_bin"] = np.arange(profile_bins)
    if "body" in ds.dims:
        indexers["body"] = np.arange(bodies)
    return ds.reindex(indexers, fill_value=fill) if fill else ds.reindex(indexers)


def _add_missing_variables(datasets: list[xr.Dataset], sizes: dict[str, int], labels: dict) -> list[xr.Dataset]:
    """Every dataset given every variable of any of them, NaN (or '') where a run lacks it."""
    templates: dict[str, xr.DataArray] = {}
    for ds in datasets:
        for name, var in ds.data_vars.items():
            templates.setdefault(name, var)
    completed = []
    for ds in datasets:
        missing = {}
        for name, template in templates.items():
            if name in ds.data_vars:
                continue
            shape = tuple(sizes[d] for d in template.dims)
            filler = np.full(shape, STRING_FILL, dtype=object) if template.dtype.kind in "OUS" else np.full(shape, np.nan)
            missing[name] = xr.Variable(template.dims, filler, template.attrs)
        if missing:
            ds = ds.assign(missing)
            ds = ds.assign_coords({d: labels[d] for d in ds.dims if d in labels and d not in ds.coords})
        completed.append(ds)
    return completed


def _column(values: list, long_name: str, units: str | None = None) -> tuple:
    """A run-wise coordinate: numbers as float (NaN for missing), the rest as strings (JSON for lists)."""
    attrs = {"long_name": long_name} | ({"units": units} if units else {})
    values = [v.item() if isinstance(v, np.generic) else v for v in values]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None for v in values)
    if numeric and any(v is not None for v in values):
        return ("run", np.array([np.nan if v is None else float(v) for v in values]), attrs)
    text = [STRING_FILL if v is None else v if isinstance(v, str) else json.dumps(v, sort_keys=True) for v in values]
    return ("run", np.array(text, dtype=object), attrs)


def _seeds(values: list) -> np.ndarray:
    if all(isinstance(v, int) and -(2**63) <= v < 2**63 for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, int) and 0 <= v < 2**64 for v in values):
        return np.array(values, dtype=np.uint64)
    return np.array([str(v) for v in values], dtype=object)


def collect(campaign_dir, *, lazy: bool | None = None, in_progress: bool = False, diverged: bool = False) -> xr.Dataset:
    """One dataset of the campaign's finished runs, dims (run, body, time), run parameters as coordinates.

    ``lazy``: open the results through dask (files stay open) instead of loading them; ``None``
    chooses lazy when the results add up to more than ``LAZY_ABOVE_BYTES``. ``in_progress``: also
    collect the runs not yet done that have an interim.nc (``pinch collect --in-progress`` writes
    them from the checkpoints), with their samples so far. ``diverged``: also collect the failed runs
    that left a diverged.nc (solver.simulation writes it when a run diverges), with their samples up
    to the divergence; they stay listed as failed, with their errors. Coordinates along ``run``: ``run_id``,
    ``replica``, ``seed``, every manifest parameter (named by its dotted key), the runs' physical
    attributes (radius or width, length, density, viscosity, mean_velocity, reynolds_number).
    Provenance from status.json (wall_time, device, ...; for a run in progress its stepping time
    and last sample time so far), ``body_count``, ``in_progress`` (1 for a run in progress) and
    ``diverged`` (1 for a run collected up to its divergence) are run-wise variables. Attributes list
    the failed, missing, in-progress and diverged runs.
    """
    campaign_dir = Path(campaign_dir)
    manifest = read_manifest(campaign_dir)
    states = run_states(campaign_dir, manifest)
    finished = {run["id"] for run in manifest["runs"]
                if states[run["id"]].get("state") == "done" and states[run["id"]]["has_result"]}
    going = {run["id"] for run in manifest["runs"]
             if in_progress and run["id"] not in finished and states[run["id"]]["has_interim"]}
    broken = {run["id"] for run in manifest["runs"]
              if diverged and states[run["id"]].get("state") == "failed" and states[run["id"]]["has_diverged"]
              and run["id"] not in going}
    done = [run for run in manifest["runs"] if run["id"] in finished or run["id"] in going or run["id"] in broken]
    failed = [run["id"] for run in manifest["runs"]
              if states[run["id"]].get("state") == "failed" and run["id"] not in going]
    missing = [run["id"] for run in manifest["runs"]
               if run["id"] not in finished and run["id"] not in going and run["id"] not in failed]
    if not done:
        raise ValueError(f"{campaign_dir}: no finished runs to collect ({len(failed)} failed, {len(missing)} not "
                         "finished, of " f"{len(manifest['runs'])}); run the campaign first"
                         + ("" if in_progress else ", or collect the runs in progress (in_progress=True)")
                         + ("" if diverged else ", or the runs that diverged (diverged=True)"))
    paths = {run["id"]: campaign_dir / "runs" / run["id"] / ("interim.nc" if run["id"] in going else
                                                             "diverged.nc" if run["id"] in broken else "result.nc")
             for run in done}
    if lazy is None:
        lazy = sum(os.path.getsize(p) for p in paths.values()) > LAZY_ABOVE_BYTES
    runs = {rid: _open(path, lazy) for rid, path in paths.items()}
    kind, lateral_variable = _check_consistent(runs, paths)

    times = _union_times([ds["time"].values for ds in runs.values()])
    bodies = max(ds.sizes.get("body", 0) for ds in runs.values())
    profile_bins = max(ds.sizes.get("profile_bin", 0) for ds in runs.values())
    padded = [_pad(ds, times, bodies, profile_bins) for ds in runs.values()]
    sizes = {"time": len(times), "body": bodies, "profile_bin": profile_bins, "component": 3, "quaternion_component": 4}
    labels = {"body": np.arange(bodies), "component": np.array(["x", "y", "z"], dtype=object),
              "quaternion_component": np.array(["x", "y", "z", "w"], dtype=object),
              "profile_bin": np.arange(profile_bins)}
    padded = _add_missing_variables(padded, sizes, labels)
    collection = xr.concat(padded, dim="run", data_vars="all", coords="minimal", compat="override",
                           join="exact", combine_attrs="override")
    collection = collection.transpose("run", "body", "time", ..., missing_dims="ignore")

    coords = {
        "run_id": ("run", np.array([run["id"] for run in done], dtype=object), {"long_name": "run id (hash of its resolved config)"}),
        "replica": ("run", np.array([int(run.get("replica", -1)) for run in done]), {"long_name": "Monte Carlo replica index"}),
        "seed": ("run", _seeds([run.get("seed", -1) for run in done]), {"long_name": "the run's random seed"}),
    }
    for name in manifest.get("parameters", []):
        coords[name] = _column([run.get("parameters", {}).get(name) for run in done], f"campaign parameter {name}")
    for name, (units, long_name) in PHYSICAL_ATTRIBUTES.items():
        values = [runs[run["id"]].attrs.get(name) for run in done]
        if any(v is not None for v in values):
            coords[name] = _column([None if v is None else float(v) for v in values], long_name, units)
    collection = collection.assign_coords(run=np.arange(len(done)), **coords)
    collection["run"].attrs = {"long_name": "index of the run in this collection"}
    if "body" in collection.dims:
        collection["body"].attrs = {"long_name": "body index within its run (NaN-padded past body_count)"}

    variables = {"body_count": ("run", np.array([runs[run["id"]].sizes.get("body", 0) for run in done]),
                                {"long_name": "bodies in the run", "units": "1"})}
    for name, (units, long_name) in RESULT_COUNTERS.items():
        values = [runs[run["id"]].attrs.get(name) for run in done]
        if any(v is not None for v in values):
            variables[name] = _column(values, long_name, units)
    for name, (units, long_name) in STATUS_FIELDS.items():
        values = [_status_field(name, states[run["id"]], runs[run["id"]], run["id"] in going) for run in done]
        variables[name] = _column(values, long_name, units)
    variables["in_progress"] = ("run", np.array([int(run["id"] in going) for run in done]),
                                {"long_name": "1 for a run still in progress (its samples so far, from interim.nc)",
                                 "units": "1"})
    variables["diverged"] = ("run", np.array([int(run["id"] in broken) for run in done]),
                             {"long_name": "1 for a run that diverged (its samples up to then, from diverged.nc)",
                              "units": "1"})
    variables["config_json"] = _column([runs[run["id"]].attrs.get("config_json") for run in done],
                                       "the run's SimulationConfig as JSON")
    collection = collection.assign(variables)

    collection.attrs = {
        "Conventions": "CF-1.10",
        "title": f"pinch campaign {manifest.get('campaign', campaign_dir.name)}: collected runs",
        "history": f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')} "
                   f"analysis.collect({str(campaign_dir)!r})",
        "source": "pinch (pinch-sph) SPH runs",
        "campaign": str(manifest.get("campaign", campaign_dir.name)),
        "campaign_dir": str(campaign_dir.resolve()),
        "description": str(manifest.get("description", "")),
        "scale": str(manifest.get("scale", "")),
        "campaign_seed": str(manifest.get("seed", "")),
        "parameters": json.dumps(list(manifest.get("parameters", []))),
        "analysis_json": json.dumps(manifest.get("analysis", {}), sort_keys=True),
        "domain_kind": kind,
        "runs_expected": len(manifest["runs"]),
        "runs_collected": len(done),
        "runs_failed": len(failed),
        "runs_missing": len(missing),
        "runs_in_progress": len(going),
        "failed_runs": " ".join(failed),
        "missing_runs": " ".join(missing),
        "in_progress_runs": " ".join(run["id"] for run in done if run["id"] in going),
        "runs_diverged": len(broken),
        "diverged_runs": " ".join(run["id"] for run in done if run["id"] in broken),
        "run_errors_json": json.dumps({rid: states[rid].get("error") for rid in failed}, sort_keys=True),
    }
    if lateral_variable:
        collection.attrs["lateral_variable"] = lateral_variable
    return collection


def _status_field(name: str, status: dict, run: xr.Dataset, going: bool):
    """A status.json field of a run; for a run in progress its stepping time and last sample time
    so far (its status.json may still hold those of an earlier, failed attempt)."""
    if going and name == "wall_time":
        return run.attrs.get("wall_time")
    if going and name == "simulated_time":
        return float(run["time"].values[-1])
    return status.get(name)


def _netcdf_attribute(value):
    """An attribute value netCDF4 can store: numbers and strings as they are, the rest as JSON."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (str, int, float, np.integer, np.floating)):
        return value
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return value
    return json.dumps(value, default=str)


def write_collection(dataset: xr.Dataset, path) -> Path:
    """Write a collection as netCDF4 (compressed floats) via a temporary file renamed into place.

    The encodings the runs' files carried are dropped: concatenated, the collection keeps the first
    run's, whose fixed string width (a body_motion of "free") would cut "no_rotation" to "no_r".
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = dataset.copy()
    out.attrs = {k: _netcdf_attribute(v) for k, v in dataset.attrs.items() if v is not None}
    for name in out.variables:
        out[name].attrs = {k: _netcdf_attribute(v) for k, v in out[name].attrs.items() if v is not None}
        out[name].encoding = {}  # the first run's file's: its string widths would cut the other runs' strings
    encoding = {name: {"zlib": True, "complevel": 4} for name, var in out.data_vars.items() if var.dtype.kind == "f"}
    temporary = path.with_name(path.name + ".partial")
    out.to_netcdf(temporary, engine="netcdf4", format="NETCDF4", encoding=encoding)
    temporary.replace(path)
    return path
