"""Finds the annuli (stable lateral positions) in pooled late-time positions: a Gaussian mixture over a uniform background.

Model: the density of r/R (or y/w) on [0, 1] is b + sum_j w_j N(mu_j, s_j), with the uniform
background b standing for bodies still between annuli (Matas et al. 2004 see them "effectively
everywhere" between the two annuli). It is fitted by expectation-maximisation for K = 1 ..
``MAX_ANNULI`` components, started at the K highest modes of a kernel density estimate, and K is
chosen by the Bayesian information criterion (3K free parameters). Then, until nothing changes:
neighbouring components whose summed density has no dip between their means deeper than
``valley_ratio`` times the lower of the two peaks merge into one (a skewed annulus is one annulus);
components wider than ``MAX_SPREAD`` join the background (an annulus is a concentration);
components with less than ``min_fraction`` of the bodies, or fewer than ``min_bodies``, are
dropped (never the heaviest, so a handful of bodies still give one annulus); the mixture is
refitted from the survivors. An annulus's position is its mean mu_j and
its fraction of bodies w_j; 1 - sum_j w_j is the fraction between annuli.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_ANNULI = 4
MAX_SPREAD = 0.12
"""Widest standard deviation in r/R (or y/w) that still counts as an annulus."""
MIN_SPREAD = 1e-3
"""Components never get narrower than this (keeps EM away from a component on a single body)."""


@dataclass(frozen=True)
class Mixture:
    """A fitted mixture: per annulus (sorted by position) mean, spread and weight; the background weight."""

    means: np.ndarray
    spreads: np.ndarray
    weights: np.ndarray
    background: float

    def responsibilities(self, positions: np.ndarray) -> np.ndarray:
        """Probability that each body belongs to each annulus: (..., annulus); NaN positions give 0."""
        x = np.asarray(positions, float)[..., None]
        component = self.weights * _normal(x, self.means, self.spreads)
        total = component.sum(axis=-1, keepdims=True) + self.background
        with np.errstate(invalid="ignore", divide="ignore"):
            share = component / total
        return np.where(np.isfinite(share), share, 0.0)


def _normal(x, mean, spread):
    return np.exp(-0.5 * ((x - mean) / spread) ** 2) / (spread * np.sqrt(2 * np.pi))


def _fit(x: np.ndarray, means, spreads, background: float = 0.05, iterations: int = 500):
    """EM for a K-Gaussian mixture plus a uniform density on [0, 1]; returns (mixture, log-likelihood)."""
    means, spreads = np.array(means, float), np.array(spreads, float)
    weights = np.full(len(means), (1 - background) / len(means))
    previous = -np.inf
    for _ in range(iterations):
        component = weights * _normal(x[:, None], means, spreads)
        total = component.sum(axis=1) + background
        loglik = float(np.log(total).sum())
        share = component / total[:, None]
        mass = share.sum(axis=0)
        keep = mass > 1e-9
        share, mass, means, spreads = share[:, keep], mass[keep], means[keep], spreads[keep]
        weights = mass / len(x)
        background = float((background / total).sum() / len(x))
        means = (share * x[:, None]).sum(axis=0) / mass
        spreads = np.maximum(np.sqrt((share * (x[:, None] - means) ** 2).sum(axis=0) / mass), MIN_SPREAD)
        if loglik - previous < 1e-9 * abs(loglik):
            break
        previous = loglik
    order = np.argsort(means)
    return Mixture(means[order], spreads[order], weights[order], background), loglik


def _kde_modes(x: np.ndarray) -> tuple[np.ndarray, float]:
    """Modes of a Gaussian KDE (Silverman bandwidth, robust spread), highest first, and the bandwidth."""
    q75, q25 = np.percentile(x, [75, 25])
    spread = min(np.std(x), (q75 - q25) / 1.34) or np.std(x) or MIN_SPREAD
    bandwidth = max(0.9 * spread * len(x) ** -0.2, 2 * MIN_SPREAD)
    grid = np.linspace(0.0, 1.0, 1001)
    density = np.exp(-0.5 * ((grid[:, None] - x[None, :]) / bandwidth) ** 2).sum(axis=1)
    inner = np.flatnonzero((density[1:-1] >= density[:-2]) & (density[1:-1] > density[2:])) + 1
    peaks = inner if len(inner) else np.array([int(np.argmax(density))])
    return grid[peaks[np.argsort(density[peaks])[::-1]]], bandwidth


def _has_dip(mixture: Mixture, i: int, valley_ratio: float) -> bool:
    """Whether the density of components i and i+1 dips between their means below valley_ratio x the lower peak."""
    pair = slice(i, i + 2)
    means, spreads, weights = mixture.means[pair], mixture.spreads[pair], mixture.weights[pair]
    between = np.linspace(means[0], means[1], 201)
    density = (weights * _normal(between[:, None], means, spreads)).sum(axis=1)
    return density.min() < valley_ratio * min(density[0], density[-1])


def _merged(mixture: Mixture, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Means and spreads with components i and i+1 replaced by one of the same mass, mean and variance."""
    w, m, s = mixture.weights[i:i + 2], mixture.means[i:i + 2], mixture.spreads[i:i + 2]
    mean = np.sum(w * m) / np.sum(w)
    spread = np.sqrt(np.sum(w * (s**2 + (m - mean) ** 2)) / np.sum(w))
    means = np.concatenate([mixture.means[:i], [mean], mixture.means[i + 2:]])
    spreads = np.concatenate([mixture.spreads[:i], [spread], mixture.spreads[i + 2:]])
    return means, spreads


def find_annuli(positions, *, min_fraction: float = 0.05, min_bodies: int = 3, valley_ratio: float = 0.5) -> Mixture:
    """The annuli of pooled late-time positions (NaN skipped); see the module docstring for the method."""
    x = np.asarray(positions, float).ravel()
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return Mixture(x.copy(), np.full(len(x), MIN_SPREAD), np.ones(len(x)), 0.0)
    modes, bandwidth = _kde_modes(x)
    best, best_bic = None, np.inf
    for k in range(1, min(MAX_ANNULI, len(modes)) + 1):
        mixture, loglik = _fit(x, modes[:k], np.full(k, bandwidth))
        bic = -2 * loglik + 3 * len(mixture.means) * np.log(len(x))
        if bic < best_bic:
            best, best_bic = mixture, bic
    needed = max(min_bodies, min_fraction * len(x)) / len(x)
    while True:
        merge = next((i for i in range(len(best.means) - 1) if not _has_dip(best, i, valley_ratio)), None)
        if merge is not None:
            means, spreads = _merged(best, merge)
        else:
            heaviest = best.weights == best.weights.max()
            keep = (best.spreads <= MAX_SPREAD) & ((best.weights >= needed) | heaviest)
            if keep.all():
                return best
            if not keep.any():
                return Mixture(np.empty(0), np.empty(0), np.empty(0), 1.0)
            means, spreads = best.means[keep], best.spreads[keep]
        best, _ = _fit(x, means, spreads, background=max(best.background, 0.01))
