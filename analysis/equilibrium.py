"""Stable lateral positions: late-time positions of bodies, the annuli they gather on, cluster-bootstrap intervals.

A body's late-time position is the mean of its r/R (or y/w) over the last ``window`` fraction of its
run. Annuli are the modes of a kernel density estimate of the pooled late-time positions
(Gaussian kernel reflected at 0 and 1; bandwidth by Silverman's rule with the robust spread
min(std, IQR/1.34), floored at ``MIN_BANDWIDTH``). Neighbouring modes merge unless the density
dips between them below ``valley_ratio`` times the lower peak, and a mode holding fewer than
``min_fraction`` of the bodies (or fewer than ``min_bodies``) merges into its neighbour. Each body
belongs to the annulus whose basin (between the density minima) holds it. Per annulus: the mean
position of its bodies and the fraction of bodies on it, with bands from the cluster bootstrap
over runs (the basins are kept fixed while resampling). In a channel the two symmetric positions
(y/w and 1 - y/w) come out as two "annuli".
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from . import bootstrap, dimensionless

MIN_BANDWIDTH = 0.01
"""Smallest kernel bandwidth in r/R (or y/w): annuli closer than a few times this are not told apart."""


@dataclass(frozen=True)
class Annulus:
    """One stable position: mean late-time position of its bodies and their fraction, with bands."""

    position: float
    position_low: float
    position_high: float
    fraction: float
    fraction_low: float
    fraction_high: float
    bodies: int
    runs: int
    lower: float
    upper: float


@dataclass(frozen=True)
class Equilibrium:
    """The annuli of a set of runs (innermost first) and how the estimate was made."""

    annuli: tuple[Annulus, ...]
    bodies: int
    runs: int
    window: float
    median_drift: float
    confidence: float
    method: str
    lateral_label: str

    def to_dict(self) -> dict:
        return asdict(self) | {"annuli": [asdict(a) for a in self.annuli]}


def _check_window(window: float) -> None:
    if not 0 < window <= 1:
        raise ValueError(f"equilibrium_window must lie in (0, 1], got {window!r}")


def _window_mask(ds: xr.Dataset, lateral: xr.DataArray, window: float) -> xr.DataArray:
    """True at the samples in the last ``window`` fraction of each run's sampled time span."""
    sampled = lateral.notnull().any("body")
    times = ds["time"].where(sampled)
    start, end = times.min("time"), times.max("time")
    return sampled & (ds["time"] >= end - window * (end - start))


def late_time_positions(ds: xr.Dataset, window: float = 0.25) -> xr.DataArray:
    """Each body's mean r/R (or y/w) over the last ``window`` fraction of its run, dims (run, body)."""
    _check_window(window)
    lateral = dimensionless.lateral_position(ds)
    mean = lateral.where(_window_mask(ds, lateral, window)).mean("time")
    return mean.transpose("run", "body").assign_attrs(
        long_name=f"mean {dimensionless.lateral_label(ds)} over the last {window:g} of the run", units="1")


def late_time_drift(ds: xr.Dataset, window: float = 0.25) -> xr.DataArray:
    """How far each body moved in r/R (or y/w) across the averaging window (last minus first sample)."""
    _check_window(window)
    lateral = dimensionless.lateral_position(ds)
    inside = lateral.where(_window_mask(ds, lateral, window)).transpose("run", "body", "time").values
    finite = np.isfinite(inside)
    first = np.argmax(finite, axis=-1)[..., None]
    last = (inside.shape[-1] - 1 - np.argmax(finite[..., ::-1], axis=-1))[..., None]
    drift = np.take_along_axis(inside, last, -1) - np.take_along_axis(inside, first, -1)
    return xr.DataArray(drift[..., 0], dims=("run", "body"), coords={"run": ds["run"]})


def _kde(grid: np.ndarray, positions: np.ndarray, bandwidth: float) -> np.ndarray:
    """Gaussian kernel density on [0, 1], reflected at both ends (unnormalised)."""
    images = np.concatenate([positions, -positions, 2 - positions])
    return np.exp(-0.5 * ((grid[:, None] - images[None, :]) / bandwidth) ** 2).sum(axis=1)


def default_bandwidth(positions: np.ndarray) -> float:
    """Silverman's rule 0.9 min(std, IQR/1.34) n^(-1/5), at least ``MIN_BANDWIDTH``."""
    positions = np.asarray(positions, float)
    q75, q25 = np.percentile(positions, [75, 25])
    spread = min(np.std(positions), (q75 - q25) / 1.34) or np.std(positions)
    return max(0.9 * spread * len(positions) ** -0.2, MIN_BANDWIDTH)


def find_annuli(positions, *, bandwidth: float | None = None, min_fraction: float = 0.05, min_bodies: int = 3,
                valley_ratio: float = 0.5) -> np.ndarray:
    """Basin boundaries of the annuli in pooled late-time positions: edges [0, b_1, ..., 1], one basin per annulus.

    See the module docstring for the method; a single annulus gives [0, 1].
    """
    positions = np.asarray(positions, float)
    positions = positions[np.isfinite(positions)]
    if len(positions) < 2:
        return np.array([0.0, 1.0])
    bandwidth = bandwidth or default_bandwidth(positions)
    grid = np.linspace(0.0, 1.0, 2001)
    density = _kde(grid, positions, bandwidth)
    rising = np.diff(density) > 0
    peaks = [i for i in range(1, len(grid) - 1) if rising[i - 1] and not rising[i]]
    peaks = peaks or [int(np.argmax(density))]
    if density[0] > density[1]:
        peaks = [0] + peaks
    if density[-1] > density[-2]:
        peaks = peaks + [len(grid) - 1]

    def valley(i, j):
        return i + int(np.argmin(density[i:j + 1]))

    merged = True
    while merged and len(peaks) > 1:
        merged = False
        for k in range(len(peaks) - 1):
            i, j = peaks[k], peaks[k + 1]
            if density[valley(i, j)] > valley_ratio * min(density[i], density[j]):
                peaks.pop(k if density[i] < density[j] else k + 1)
                merged = True
                break

    needed = max(min_bodies, min_fraction * len(positions))
    while len(peaks) > 1:
        edges = np.array([0.0] + [grid[valley(peaks[k], peaks[k + 1])] for k in range(len(peaks) - 1)] + [1.0])
        counts = np.histogram(positions, edges)[0]
        small = int(np.argmin(counts))
        if counts[small] >= needed:
            return edges
        neighbours = [n for n in (small - 1, small + 1) if 0 <= n < len(peaks)]
        shallower = max(neighbours, key=lambda n: density[valley(*sorted((peaks[n], peaks[small])))])
        peaks.pop(small if density[peaks[small]] <= density[peaks[shallower]] else shallower)
    return np.array([0.0, 1.0])


def equilibrium_from_positions(positions, *, window: float = float("nan"), drift=None, confidence: float = 0.95,
                               method: str = "bca", resamples: int = 2000, seed=0, lateral_label: str = "r/R",
                               **detector) -> Equilibrium:
    """Annuli of late-time positions (run, body) with cluster-bootstrap bands; ``detector`` goes to ``find_annuli``."""
    positions = np.asarray(positions, float)
    edges = find_annuli(positions.ravel(), **detector)
    n_runs, k = positions.shape[0], len(edges) - 1
    finite = np.isfinite(positions)
    which = np.clip(np.searchsorted(edges, positions, side="right") - 1, 0, k - 1)
    member = (which[..., None] == np.arange(k)) & finite[..., None]            # (run, body, annulus)
    counts = member.sum(axis=1).astype(float)                                    # (run, annulus)
    sums = np.where(member, positions[..., None], 0.0).sum(axis=1)               # (run, annulus)

    def statistic(indices):
        weights = bootstrap.run_multiplicities(indices, n_runs)
        n, s = weights @ counts, weights @ sums
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = s / n
            fraction = n / n.sum(axis=-1, keepdims=True)
        return np.moveaxis(np.concatenate([mean, fraction], axis=-1), -1, 0)

    band = bootstrap.cluster_bootstrap(statistic, n_runs, confidence=confidence, method=method,
                                       resamples=resamples, seed=seed)
    annuli = tuple(
        Annulus(position=float(band.estimate[j]), position_low=float(band.low[j]), position_high=float(band.high[j]),
                fraction=float(band.estimate[k + j]), fraction_low=float(band.low[k + j]),
                fraction_high=float(band.high[k + j]), bodies=int(counts[:, j].sum()),
                runs=int((counts[:, j] > 0).sum()), lower=float(edges[j]), upper=float(edges[j + 1]))
        for j in range(k))
    drift = np.asarray(drift, float) if drift is not None else np.array([np.nan])
    return Equilibrium(annuli=annuli, bodies=int(finite.sum()), runs=int(finite.any(axis=1).sum()), window=window,
                       median_drift=float(np.nanmedian(np.abs(drift))) if np.isfinite(drift).any() else float("nan"),
                       confidence=confidence, method=method, lateral_label=lateral_label)


def equilibrium(ds: xr.Dataset, *, window: float = 0.25, confidence: float = 0.95, method: str = "bca",
                resamples: int = 2000, seed=0, **detector) -> Equilibrium:
    """Stable position(s) of the bodies of a collection from their late-time positions."""
    return equilibrium_from_positions(
        late_time_positions(ds, window).values, window=window, drift=late_time_drift(ds, window).values,
        confidence=confidence, method=method, resamples=resamples, seed=seed,
        lateral_label=dimensionless.lateral_label(ds), **detector)


def equilibrium_by_parameter(ds: xr.Dataset, parameter: str, **options) -> list[tuple[object, Equilibrium]]:
    """``equilibrium`` of each group of runs sharing a value of the run coordinate ``parameter``, sorted by value."""
    if parameter not in ds.coords or ds[parameter].dims != ("run",):
        known = [name for name, c in ds.coords.items() if c.dims == ("run",)]
        raise KeyError(f"parameter {parameter!r} is not a run coordinate of the collection; known: {known}")
    values = ds[parameter].values
    groups = []
    for value in sorted(set(values.tolist()), key=lambda v: (isinstance(v, str), v)):
        runs = np.flatnonzero(values == value)
        groups.append((value, equilibrium(ds.isel(run=runs), **options)))
    return groups
