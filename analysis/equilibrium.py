"""Stable lateral positions: late-time positions of bodies and the annuli they settle on, with cluster-bootstrap intervals.

A body's late-time position is the mean of its r/R (or y/w) over the last ``window`` fraction of
its run's sampled time span. The annuli are found in the pooled late-time positions by
``annuli.find_annuli`` (Gaussian mixture over a uniform background, number of annuli by BIC).
Per annulus: its position (the responsibility-weighted mean of the bodies, i.e. the mixture mean)
and the fraction of all bodies on it (the summed responsibilities over the body count), with
bands from the cluster bootstrap over runs, the responsibilities kept fixed while resampling.
The bodies on no annulus (the background) make up the rest. In a channel the two symmetric
positions y/w and 1 - y/w come out as two "annuli".

Late-time positions are equilibria only once the bodies have settled: ``settled`` asks that 90% of
the bodies drift by at most SETTLED_DRIFT across the window, and in a pipe that the bodies have
travelled at least MIN_SETTLING_DISTANCE (the paper's first section of Fig. 6: before it the
distribution has hardly left its start), so that a run too short to migrate is not read as one
at equilibrium at its release positions.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
import xarray as xr

from . import bootstrap, dimensionless
from .annuli import find_annuli

#: Largest drift of r/R (or y/w) across the averaging window of 90% of settled bodies: half the
#: 0.01 to which the references quote stable positions.
SETTLED_DRIFT = 0.005
#: The share of bodies that must drift less than SETTLED_DRIFT (a few stragglers in a large ensemble
#: are allowed; in a group of two runs, both must have settled).
SETTLED_SHARE = 0.9
#: Smallest dimensionless distance L (paper section 3.4) a pipe's bodies must have travelled to be
#: settled: the first section of the paper's Fig. 6.
MIN_SETTLING_DISTANCE = 0.08


@dataclass(frozen=True)
class Annulus:
    """One stable position and the fraction of all bodies on it, with bands; its spread (std), the bodies
    more likely on it than not, the runs they are in, and the SETTLED_SHARE quantile of those bodies'
    drift across the window (NaN without drifts)."""

    position: float
    position_low: float
    position_high: float
    fraction: float
    fraction_low: float
    fraction_high: float
    spread: float
    bodies: int
    runs: int
    settling_drift: float = float("nan")


@dataclass(frozen=True)
class Equilibrium:
    """The annuli of a set of runs (innermost first), the fraction of bodies between them, how it was estimated."""

    annuli: tuple[Annulus, ...]
    between: float
    bodies: int
    runs: int
    window: float
    median_drift: float
    confidence: float
    method: str
    lateral_label: str
    distance_reached: float = float("nan")
    settling_drift: float = float("nan")

    def to_dict(self) -> dict:
        return asdict(self) | {"annuli": [asdict(a) for a in self.annuli]}

    def settled(self) -> tuple[bool, str]:
        """Whether the bodies have settled (module docstring), and if not, why not."""
        return self._settled(self.settling_drift, "the bodies")

    def annulus_settled(self, index: int) -> tuple[bool, str]:
        """Whether the bodies on annulus ``index`` have settled, and if not, why not: an annulus can be
        an equilibrium while bodies elsewhere (released on the other side of it) are still on their way."""
        return self._settled(self.annuli[index].settling_drift, f"the bodies on annulus {index + 1}")

    def _settled(self, drift: float, whose: str) -> tuple[bool, str]:
        if not np.isfinite(drift) or drift > SETTLED_DRIFT:
            return False, (f"{SETTLED_SHARE:.0%} of {whose} drift by up to {drift:.3g} across the "
                           f"last {self.window:g} of the runs, more than {SETTLED_DRIFT:g}")
        if np.isfinite(self.distance_reached) and self.distance_reached < MIN_SETTLING_DISTANCE:
            return False, (f"the bodies travelled at most L = {self.distance_reached:.3g}, short of "
                           f"L = {MIN_SETTLING_DISTANCE:g}")
        return True, ""


def _check_window(window: float) -> None:
    if not 0 < window <= 1:
        raise ValueError(f"the late-time window (analysis.equilibrium_window) must lie in (0, 1], got {window!r}")


def late_window(ds: xr.Dataset, lateral: xr.DataArray, window: float) -> xr.DataArray:
    """True at the samples in the last ``window`` fraction of each run's sampled time span (the samples where any
    body has a ``lateral`` position), the window every late-time mean of a run is taken over."""
    _check_window(window)
    sampled = lateral.notnull().any("body")
    times = ds["time"].where(sampled)
    start, end = times.min("time"), times.max("time")
    return sampled & (ds["time"] >= end - window * (end - start))


def late_time_positions(ds: xr.Dataset, window: float = 0.25) -> xr.DataArray:
    """Each body's mean r/R (or y/w) over the last ``window`` fraction of its run, dims (run, body)."""
    lateral = dimensionless.lateral_position(ds)
    mean = lateral.where(late_window(ds, lateral, window)).mean("time")
    return mean.transpose("run", "body").assign_attrs(
        long_name=f"mean {dimensionless.lateral_label(ds)} over the last {window:g} of the run", units="1")


def late_time_drift(ds: xr.Dataset, window: float = 0.25) -> xr.DataArray:
    """How far each body moved in r/R (or y/w) across the averaging window (last minus first sample)."""
    lateral = dimensionless.lateral_position(ds)
    inside = lateral.where(late_window(ds, lateral, window)).transpose("run", "body", "time").values
    finite = np.isfinite(inside)
    first = np.argmax(finite, axis=-1)[..., None]
    last = (inside.shape[-1] - 1 - np.argmax(finite[..., ::-1], axis=-1))[..., None]
    drift = np.take_along_axis(inside, last, -1) - np.take_along_axis(inside, first, -1)
    return xr.DataArray(drift[..., 0], dims=("run", "body"), coords={"run": ds["run"]})


def equilibrium_from_positions(positions, *, window: float = float("nan"), drift=None, confidence: float = 0.95,
                               method: str = "bca", resamples: int = 2000, seed=0, lateral_label: str = "r/R",
                               **detector) -> Equilibrium:
    """Annuli of late-time positions (run, body) with cluster-bootstrap bands; ``detector`` goes to ``find_annuli``."""
    positions = np.asarray(positions, float)
    mixture = find_annuli(positions, **detector)
    n_runs, k = positions.shape[0], len(mixture.means)
    finite = np.isfinite(positions)
    share = mixture.responsibilities(positions)                                  # (run, body, annulus)
    mass = share.sum(axis=1)                                                     # (run, annulus)
    moment = (share * np.where(finite, positions, 0.0)[..., None]).sum(axis=1)   # (run, annulus)
    bodies = finite.sum(axis=1).astype(float)                                    # (run,)

    def statistic(indices):
        weights = bootstrap.run_multiplicities(indices, n_runs)
        on, first, total = weights @ mass, weights @ moment, (weights @ bodies)[..., None]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.moveaxis(np.concatenate([first / on, on / total], axis=-1), -1, 0)

    if k:
        band = bootstrap.cluster_bootstrap(statistic, n_runs, confidence=confidence, method=method,
                                           resamples=resamples, seed=seed)
    # a body belongs to an annulus when it is more likely on it than not
    belongs = [(share[..., j] > 0.5) for j in range(k)]
    drift = np.full(positions.shape, np.nan) if drift is None else np.asarray(drift, float)   # (run, body)
    annuli = tuple(
        Annulus(position=float(band.estimate[j]), position_low=float(band.low[j]), position_high=float(band.high[j]),
                fraction=float(band.estimate[k + j]), fraction_low=float(band.low[k + j]),
                fraction_high=float(band.high[k + j]), spread=float(mixture.spreads[j]),
                bodies=int(belongs[j].sum()), runs=int(belongs[j].any(axis=1).sum()),
                settling_drift=_drift_quantile(drift[belongs[j]]))
        for j in range(k))
    between = 1 - sum(a.fraction for a in annuli)
    return Equilibrium(annuli=annuli, between=float(between if between > 1e-9 else 0.0), bodies=int(finite.sum()),
                       runs=int(finite.any(axis=1).sum()), window=window,
                       median_drift=float(np.nanmedian(np.abs(drift))) if np.isfinite(drift).any() else float("nan"),
                       settling_drift=_drift_quantile(drift),
                       confidence=confidence, method=method, lateral_label=lateral_label)


def _drift_quantile(drift: np.ndarray) -> float:
    """The SETTLED_SHARE quantile of |drift| over the bodies that have one (NaN if none)."""
    drift = np.abs(np.asarray(drift, float))
    return float(np.nanquantile(drift, SETTLED_SHARE)) if np.isfinite(drift).any() else float("nan")


def equilibrium(ds: xr.Dataset, *, window: float = 0.25, confidence: float = 0.95, method: str = "bca",
                resamples: int = 2000, seed=0, **detector) -> Equilibrium:
    """Stable position(s) of the bodies of a collection from their late-time positions; in a pipe
    with the largest dimensionless distance L its bodies reached."""
    found = equilibrium_from_positions(
        late_time_positions(ds, window).values, window=window, drift=late_time_drift(ds, window).values,
        confidence=confidence, method=method, resamples=resamples, seed=seed,
        lateral_label=dimensionless.lateral_label(ds), **detector)
    if dimensionless.domain_kind(ds) != "pipe":
        return found
    reached = dimensionless.dimensionless_distance(ds, np.abs(ds["body_travel"])).values
    return replace(found, distance_reached=float(np.nanmax(reached)) if np.isfinite(reached).any() else float("nan"))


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
