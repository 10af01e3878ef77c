"""Each body's lateral position where its unwrapped travel first crosses an axial section, or at given times.

A section at dimensionless distance L (paper §3.4) sits at the travel l = L / (dL/dl) of each body
(``dimensionless.travel_at_distance``). Between samples the trajectory is taken as straight: the
crossing is linearly interpolated between the last sample before it and the first at or past it,
which is exact for trajectories that are straight lines in (travel, lateral position). NaN marks a
body that never reaches the section (or the time) and padding.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from . import dimensionless


def _forward_fill(values: np.ndarray) -> np.ndarray:
    """NaN gaps along the last axis replaced by the last finite value before them (leading NaN stay)."""
    finite = np.isfinite(values)
    index = np.where(finite, np.arange(values.shape[-1]), 0)
    np.maximum.accumulate(index, axis=-1, out=index)
    filled = np.take_along_axis(values, index, axis=-1)
    seen = np.logical_or.accumulate(finite, axis=-1)
    return np.where(seen, filled, np.nan)


def first_crossing(travel: np.ndarray, values: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``values`` where ``travel`` first reaches ``target``, interpolated linearly; NaN if never.

    ``travel`` and ``values`` have samples along the last axis (NaN allowed: gaps are skipped);
    ``target`` broadcasts against ``travel[..., 0]``. A target at or below the first sample gives
    the first sample's value.
    """
    travel, values = _forward_fill(np.asarray(travel, float)), _forward_fill(np.asarray(values, float))
    target = np.broadcast_to(np.asarray(target, float), travel.shape[:-1])[..., None]
    past = travel >= target
    reached = past.any(axis=-1)
    after = np.argmax(past, axis=-1)[..., None]
    before = np.maximum(after - 1, 0)
    t0, t1 = np.take_along_axis(travel, before, -1), np.take_along_axis(travel, after, -1)
    v0, v1 = np.take_along_axis(values, before, -1), np.take_along_axis(values, after, -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        weight = np.where(t1 > t0, (target - t0) / (t1 - t0), 1.0)
    crossing = (v0 + weight * (v1 - v0))[..., 0]
    return np.where(reached, crossing, np.nan)


def lateral_at_sections(ds: xr.Dataset, sections) -> xr.DataArray:
    """r/R (or y/w) of each body at its first crossing of each section L, dims (run, body, section)."""
    sections = np.asarray(sections, float)
    if np.any(sections < 0) or not np.all(np.isfinite(sections)):
        raise ValueError(f"sections must be finite dimensionless distances L >= 0, got {sections.tolist()}")
    lateral = dimensionless.lateral_position(ds).transpose("run", "body", "time").values
    travel = ds["body_travel"].transpose("run", "body", "time").values
    per_travel = dimensionless.travel_at_distance(ds, 1.0).transpose("run", "body").values
    crossings = np.stack([first_crossing(travel, lateral, per_travel * L) for L in sections], axis=-1)
    return xr.DataArray(crossings, dims=("run", "body", "section"),
                        coords={"run": ds["run"], "section_value": ("section", sections)},
                        attrs={"long_name": f"{dimensionless.lateral_label(ds)} at the first crossing of L",
                               "units": "1"})


def lateral_at_times(ds: xr.Dataset, times) -> xr.DataArray:
    """r/R (or y/w) of each body at each time [s], interpolated linearly, dims (run, body, section)."""
    times = np.asarray(times, float)
    if np.any(times < 0) or not np.all(np.isfinite(times)):
        raise ValueError(f"times must be finite and >= 0 [s], got {times.tolist()}")
    lateral = dimensionless.lateral_position(ds).transpose("run", "body", "time").values
    sample_times = np.broadcast_to(ds["time"].values, lateral.shape)
    sample_times = np.where(np.isfinite(lateral), sample_times, np.nan)
    at = np.stack([first_crossing(sample_times, lateral, np.full(lateral.shape[:-1], t)) for t in times], axis=-1)
    return xr.DataArray(at, dims=("run", "body", "section"),
                        coords={"run": ds["run"], "section_value": ("section", times)},
                        attrs={"long_name": f"{dimensionless.lateral_label(ds)} at the time", "units": "1"})
