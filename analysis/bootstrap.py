"""Cluster bootstrap confidence intervals with the run as the resampling unit, through scipy.stats.bootstrap.

Bodies of one run share a flow and interact, so they are not independent; runs are. The data
handed to ``scipy.stats.bootstrap`` are therefore the run indices 0..n-1, and a statistic receives
resampled index arrays and pools the bodies of the runs they name (paper §3.4 uses a bootstrap
for its 95% bands; the paper does not say what it resampled).
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

METHODS = ("bca", "percentile")
MIN_DEFINED_FRACTION = 0.9
"""A band that BCa cannot give (some resamples undefined, as a ratio over an empty bin) falls back to the
percentile band of the defined resamples when at least this fraction of them is defined."""


@dataclass(frozen=True)
class Interval:
    """A statistic and its confidence band, arrays of the statistic's shape."""

    estimate: np.ndarray
    low: np.ndarray
    high: np.ndarray


def _rng_keyword(seed) -> dict:
    """scipy >= 1.15 takes ``rng``; older versions ``random_state``."""
    import scipy.stats

    if "rng" in inspect.signature(scipy.stats.bootstrap).parameters:
        return {"rng": np.random.default_rng(seed)}
    return {"random_state": np.random.default_rng(seed)}


def run_multiplicities(indices: np.ndarray, runs: int) -> np.ndarray:
    """How often each run appears in each resample: (..., m) run indices -> (..., runs) counts.

    Pooled per-run sums of a resample are then ``run_multiplicities(indices, runs) @ per_run_sums``,
    which needs memory for (..., runs) numbers only, however many bins or bodies a run has.
    """
    indices = np.asarray(indices, int)
    batch = indices.shape[:-1]
    flat = indices.reshape(-1, indices.shape[-1])
    offsets = (np.arange(flat.shape[0]) * runs)[:, None]
    counts = np.bincount((flat + offsets).ravel(), minlength=flat.shape[0] * runs)
    return counts.reshape(batch + (runs,)).astype(float)


def check_settings(confidence: float, method: str, resamples: int) -> None:
    """Raise ValueError naming the setting and the rule it breaks."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    if method not in METHODS:
        raise ValueError(f"bootstrap method must be one of {METHODS}, got {method!r}")
    if int(resamples) != resamples or resamples < 2:
        raise ValueError(f"resamples must be an integer >= 2, got {resamples!r}")


def cluster_bootstrap(statistic: Callable[[np.ndarray], np.ndarray], runs: int, *, confidence: float = 0.95,
                      method: str = "bca", resamples: int = 2000, seed=0) -> Interval:
    """Confidence band of ``statistic`` resampling whole runs.

    ``statistic(indices)`` gets an integer array of shape (..., runs) of run indices (resampled with
    replacement along the last axis) and returns an array of shape (k, ...): k outputs per
    resample. The estimate is the statistic of all runs once each. Where the resampled statistic
    never varies (an empty bin, say) the band collapses onto the estimate; where BCa fails because
    some resamples are undefined (NaN), the percentile band of the defined ones is used if at least
    ``MIN_DEFINED_FRACTION`` are defined, else NaN; with fewer than two runs there is no band (NaN).
    """
    import scipy.stats

    check_settings(confidence, method, resamples)
    everything = np.arange(runs)
    estimate = np.asarray(statistic(everything), float)
    if runs < 2:
        nan = np.full_like(estimate, np.nan)
        return Interval(estimate, nan, nan.copy())

    def vectorised(indices, axis=-1):
        return statistic(np.moveaxis(np.asarray(indices, int), axis, -1))

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=scipy.stats.DegenerateDataWarning)
        warnings.filterwarnings("ignore", category=RuntimeWarning)
        result = scipy.stats.bootstrap((everything,), vectorised, n_resamples=int(resamples), vectorized=True,
                                       method="BCa" if method == "bca" else "percentile",
                                       confidence_level=confidence, **_rng_keyword(seed))
    low = np.asarray(result.confidence_interval.low, float).reshape(estimate.shape)
    high = np.asarray(result.confidence_interval.high, float).reshape(estimate.shape)
    distribution = np.asarray(result.bootstrap_distribution, float).reshape(estimate.shape + (-1,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        constant = np.nanmax(distribution, axis=-1) == np.nanmin(distribution, axis=-1)
        mostly_defined = np.isfinite(distribution).mean(axis=-1) >= MIN_DEFINED_FRACTION
        tail = 50 * (1 - confidence)
        fallback_low, fallback_high = np.nanpercentile(distribution, [tail, 100 - tail], axis=-1)
    failed = np.isfinite(estimate) & ~(np.isfinite(low) & np.isfinite(high)) & mostly_defined
    low = np.where(constant, estimate, np.where(failed, fallback_low, low))
    high = np.where(constant, estimate, np.where(failed, fallback_high, high))
    return Interval(estimate, low, high)


def band_width_versus_runs(band_of_runs: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], runs: int, *,
                           run_counts=None, subsamples: int = 5, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """Mean band width (high - low, averaged over the statistic's finite entries) against the run count.

    For each n in ``run_counts`` (default: doubling from 4 up to all runs; a bootstrap over fewer runs
    says little about its own width), ``subsamples`` random
    subsets of n distinct runs are drawn and ``band_of_runs(subset) -> (low, high)`` is called on
    each; the widths are averaged. Returns (run counts, mean widths). Bands narrow roughly as
    n^(-1/2): a flat tail says more runs will not help, a steep one says they will.
    """
    if runs < 2:
        return np.array([runs]), np.array([np.nan])
    if run_counts is None:
        run_counts = sorted({*(2 ** k for k in range(2, int(np.log2(runs)) + 1)), runs})
    run_counts = np.array([n for n in run_counts if 2 <= n <= runs], int)
    generator = np.random.default_rng(seed)
    widths = []
    for n in run_counts:
        draws = 1 if n == runs else subsamples
        per_draw = []
        for _ in range(draws):
            subset = np.sort(generator.choice(runs, size=n, replace=False))
            low, high = band_of_runs(subset)
            width = np.asarray(high, float) - np.asarray(low, float)
            per_draw.append(np.nanmean(width) if np.isfinite(width).any() else np.nan)
        widths.append(np.nanmean(per_draw) if np.isfinite(per_draw).any() else np.nan)
    return run_counts, np.array(widths)
