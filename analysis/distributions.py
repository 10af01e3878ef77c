"""Radial (or wall-normal) distributions of bodies at axial sections or times, per unit area, with cluster-bootstrap bands.

Normalisation (paper §3.4, Figs. 6 and 9): bin i of r/R in [s_i, s_{i+1}) holds a fraction
m_i = s_{i+1}^2 - s_i^2 of a pipe's cross-section (m_i = s_{i+1} - s_i across a channel). With n_i
of N bodies in it, the density is f_i = n_i / (N m_i): a probability density per unit
cross-section area in units of the whole section (sum_i f_i m_i = 1), so a suspension uniform over
the whole section has f = 1 everywhere, and one uniform over the reachable disc r <= R - a has
f = (1 - a/R)^-2 there. ``relative`` is f_i at the section over f_i of the same runs' bodies at t = 0
(paper Fig. 9: "normalized by the initial uniform distribution").
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from . import bootstrap, dimensionless, sections


def bin_edges(bins: int) -> np.ndarray:
    """Edges of ``bins`` equal bins of r/R (or y/w) over [0, 1]."""
    if int(bins) != bins or bins < 2:
        raise ValueError(f"bins must be an integer >= 2, got {bins!r}")
    return np.linspace(0.0, 1.0, int(bins) + 1)


def bin_measure(domain_kind: str, edges: np.ndarray) -> np.ndarray:
    """Fraction of the cross-section in each bin: s_{i+1}^2 - s_i^2 (pipe), s_{i+1} - s_i (channel, duct)."""
    if domain_kind == "pipe":
        return np.diff(edges**2)
    if domain_kind in ("channel", "duct"):
        return np.diff(edges)
    raise ValueError(f"no lateral distribution for a {domain_kind!r} domain (only pipe, channel, duct)")


def counts_per_run(positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Bodies of each run in each bin: positions (..., run, body) -> counts (..., run, bin); NaN are skipped."""
    positions = np.asarray(positions, float)
    bins = len(edges) - 1
    which = np.clip(np.searchsorted(edges, positions, side="right") - 1, 0, bins - 1)
    inside = np.isfinite(positions) & (positions >= edges[0]) & (positions <= edges[-1])
    one_hot = (which[..., None] == np.arange(bins)) & inside[..., None]
    return one_hot.sum(axis=-2).astype(float)


def area_density(counts: np.ndarray, measure: np.ndarray) -> np.ndarray:
    """f_i = n_i / (N m_i) along the last axis (NaN where N = 0)."""
    total = counts.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, counts / (total * measure), np.nan)


def _pooled_density(weights: np.ndarray, counts: np.ndarray, measure: np.ndarray) -> np.ndarray:
    """Density of the resamples: weights (..., run), counts (run, ..., bin) -> (..., <counts' middle>, bin)."""
    pooled = np.tensordot(weights, counts, axes=([-1], [0]))
    return area_density(pooled, measure)


def distribution_from_positions(at_sections, initial, *, domain_kind: str, bins: int = 20, confidence: float = 0.95,
                                method: str = "bca", resamples: int = 2000, seed=0, section_kind=None,
                                section_value=None, section_t_star=None, section_label=None,
                                lateral_label: str = "r/R") -> xr.Dataset:
    """Densities with cluster-bootstrap bands from positions at sections (section, run, body) and at t = 0 (run, body).

    NaN positions (bodies that did not reach a section, padding) are skipped. The section
    descriptors default to "section" / its index; ``radial_distribution`` fills them in.
    Returns the dataset ``radial_distribution`` documents.
    """
    bootstrap.check_settings(confidence, method, resamples)
    at_sections, initial = np.asarray(at_sections, float), np.asarray(initial, float)
    edges = bin_edges(bins)
    measure = bin_measure(domain_kind, edges)
    run_counts = counts_per_run(at_sections, edges)            # (section, run, bin)
    initial_counts = counts_per_run(initial, edges)            # (run, bin)
    by_run = np.moveaxis(run_counts, 1, 0)                     # (run, section, bin)
    n_sections, n_runs = run_counts.shape[:2]

    def statistic(indices):
        weights = bootstrap.run_multiplicities(indices, n_runs)
        density = _pooled_density(weights, by_run, measure)                      # (..., section, bin)
        initial_density = _pooled_density(weights, initial_counts, measure)[..., None, :]
        with np.errstate(invalid="ignore", divide="ignore"):
            relative = np.where(initial_density > 0, density / initial_density, np.nan)
        stacked = np.stack([density, relative], axis=-3)                         # (..., 2, section, bin)
        return np.moveaxis(stacked.reshape(stacked.shape[:-3] + (-1,)), -1, 0)

    band = bootstrap.cluster_bootstrap(statistic, n_runs, confidence=confidence, method=method,
                                       resamples=resamples, seed=seed)
    shape = (2, n_sections, len(measure))
    estimate, low, high = (np.reshape(a, shape) for a in (band.estimate, band.low, band.high))
    index = np.arange(n_sections)
    section_kind = np.array(["section"] * n_sections if section_kind is None else section_kind, dtype=object)
    section_value = index.astype(float) if section_value is None else np.asarray(section_value, float)
    section_t_star = np.full(n_sections, np.nan) if section_t_star is None else np.asarray(section_t_star, float)
    section_label = [f"section {i}" for i in index] if section_label is None else section_label
    dims = ("section", "bin")
    density_attrs = {"units": "1", "long_name": f"bodies per unit cross-section area, probability density in "
                     f"{lateral_label} normalised over the whole section (uniform = 1)"}
    relative_attrs = {"units": "1", "long_name": "density relative to the same runs' density at t = 0"}
    return xr.Dataset(
        {
            "density": (dims, estimate[0], density_attrs),
            "density_low": (dims, low[0], density_attrs | {"long_name": "lower band of density"}),
            "density_high": (dims, high[0], density_attrs | {"long_name": "upper band of density"}),
            "relative": (dims, estimate[1], relative_attrs),
            "relative_low": (dims, low[1], relative_attrs | {"long_name": "lower band of relative"}),
            "relative_high": (dims, high[1], relative_attrs | {"long_name": "upper band of relative"}),
            "initial_density": ("bin", area_density(initial_counts.sum(axis=0), measure), density_attrs),
            "bodies": ("section", run_counts.sum(axis=(1, 2)).astype(int), {"long_name": "bodies that reached the section"}),
            "runs": ("section", (run_counts.sum(axis=2) > 0).sum(axis=1), {"long_name": "runs with a body at the section"}),
            "run_counts": (("section", "run", "bin"), run_counts, {"long_name": "bodies of each run in each bin"}),
            "initial_run_counts": (("run", "bin"), initial_counts, {"long_name": "bodies of each run in each bin at t = 0"}),
        },
        coords={
            "section_kind": ("section", section_kind),
            "section_value": ("section", section_value, {"long_name": "L (kind 'L') or time [s] (kind 'time')"}),
            "section_t_star": ("section", section_t_star, {"long_name": "t* of a time section (runs' mean V / D_Re)"}),
            "section_label": ("section", np.array(section_label, dtype=object)),
            "bin_lower": ("bin", edges[:-1]), "bin_upper": ("bin", edges[1:]),
            "bin_centre": ("bin", 0.5 * (edges[1:] + edges[:-1])),
            "bin_measure": ("bin", measure, {"long_name": "fraction of the cross-section in the bin"}),
        },
        attrs={"domain_kind": domain_kind, "lateral_label": lateral_label, "confidence": confidence,
               "method": method, "resamples": int(resamples), "seed": str(seed)},
    )


def radial_distribution(ds: xr.Dataset, *, sections_at=(), times=(), bins: int = 20, confidence: float = 0.95,
                        method: str = "bca", resamples: int = 2000, seed=0) -> xr.Dataset:
    """Distributions of r/R (or y/w) at sections L and at times [s], with cluster-bootstrap bands.

    Dims (section, bin); sections first (``section_kind`` "L"), then times ("time", with
    ``section_t_star`` = t V / D_Re averaged over runs). Variables: ``density`` (f, see the module
    docstring) and ``relative`` (f over the initial f), each with ``_low``/``_high`` bands at
    ``confidence``; ``initial_density`` (t = 0); ``bodies`` and ``runs`` that reached each
    section; ``run_counts`` (section, run, bin) and ``initial_run_counts`` (run, bin), the per-run
    data the bands were resampled from.
    """
    parts, kinds = [], []
    if len(sections_at):
        parts.append(sections.lateral_at_sections(ds, sections_at))
        kinds += ["L"] * len(sections_at)
    if len(times):
        parts.append(sections.lateral_at_times(ds, times))
        kinds += ["time"] * len(times)
    if not parts:
        raise ValueError("radial_distribution needs at least one section (L) or time")
    at_sections = xr.concat(parts, dim="section").transpose("section", "run", "body").values
    initial = sections.lateral_at_times(ds, [float(ds["time"].min())]).isel(section=0).transpose("run", "body").values
    values = np.concatenate([np.asarray(sections_at, float), np.asarray(times, float)])
    t_star_per_second = float((dimensionless.physical(ds, "mean_velocity") / dimensionless.reynolds_length(ds)).mean())
    t_star = np.where(np.array(kinds) == "time", values * t_star_per_second, np.nan)
    labels = [f"L = {v:g}" if k == "L" else f"t = {v:g} s (t* = {ts:.3g})" for k, v, ts in zip(kinds, values, t_star)]
    result = distribution_from_positions(
        at_sections, initial, domain_kind=dimensionless.domain_kind(ds), bins=bins, confidence=confidence,
        method=method, resamples=resamples, seed=seed, section_kind=kinds, section_value=values,
        section_t_star=t_star, section_label=labels, lateral_label=dimensionless.lateral_label(ds))
    return result.assign_coords(run=ds["run"].values)


def band_width_curve(distribution: xr.Dataset, *, run_counts=None, subsamples: int = 5,
                     resamples: int | None = None, seed=0) -> xr.DataArray:
    """Mean width of the density band against the number of runs, per section: dims (section, runs).

    Uses the distribution's own confidence and method; ``resamples`` defaults to its own too.
    """
    counts = distribution["run_counts"].transpose("run", "section", "bin").values
    measure = distribution["bin_measure"].values
    confidence, method = distribution.attrs["confidence"], distribution.attrs["method"]
    resamples = resamples or distribution.attrs["resamples"]
    n_runs = counts.shape[0]
    curves = []
    for s in range(counts.shape[1]):
        per_run = counts[:, s, :]

        def band_of_runs(subset, per_run=per_run):
            chosen = per_run[subset]

            def statistic(indices):
                density = _pooled_density(bootstrap.run_multiplicities(indices, len(subset)), chosen, measure)
                return np.moveaxis(density, -1, 0)

            band = bootstrap.cluster_bootstrap(statistic, len(subset), confidence=confidence, method=method,
                                               resamples=resamples, seed=seed)
            return band.low, band.high

        counts_used, widths = bootstrap.band_width_versus_runs(band_of_runs, n_runs, run_counts=run_counts,
                                                              subsamples=subsamples, seed=seed)
        curves.append(widths)
    return xr.DataArray(np.array(curves), dims=("section", "runs"),
                        coords={"runs": counts_used, "section_label": ("section", distribution["section_label"].values)},
                        attrs={"long_name": "mean width of the density band over bins", "units": "1",
                               "confidence": confidence, "method": method})
