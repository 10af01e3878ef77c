"""Radial distributions: area normalisation, coverage of the cluster-bootstrap band, band width against run count."""

import numpy as np
import pytest
import xarray as xr
from scipy.stats import norm

from analysis import band_width_curve, radial_distribution
from analysis.distributions import area_density, bin_edges, bin_measure, counts_per_run, distribution_from_positions

from .synthetic import mean_velocity, migrating, run_dataset, uniform_disc


def test_uniform_suspension_is_flat_per_unit_area():
    """Bodies uniform over the reachable disc r/R <= 0.9: f = 1/0.81 in every bin within 4 binomial sigma;
    the same counts per unit r/R are not flat (they grow like r), so the area weighting is what flattens it."""
    rng = np.random.default_rng(5)
    n, reach, bins = 40_000, 0.9, 18
    positions = uniform_disc(rng, n, reach)[None, :]
    edges = bin_edges(bins) * reach
    measure = bin_measure("pipe", edges)
    counts = counts_per_run(positions, edges).sum(axis=0)
    density = area_density(counts, measure)
    expected = 1 / reach**2
    p = measure / reach**2
    sigma = expected * np.sqrt((1 - p) / (n * p))
    assert np.all(np.abs(density - expected) < 4 * sigma)
    assert np.sum(density * measure) == pytest.approx(1.0)
    per_unit_r = counts / np.diff(edges)
    assert per_unit_r[-1] > 10 * per_unit_r[0]


def test_channel_uniform_is_flat_and_pipe_accepts_the_whole_section():
    rng = np.random.default_rng(6)
    y = rng.uniform(0, 1, 30_000)[None, :]
    edges = bin_edges(10)
    density = area_density(counts_per_run(y, edges).sum(0), bin_measure("channel", edges))
    assert np.all(np.abs(density - 1) < 4 * np.sqrt(0.9 / (30_000 * 0.1)))
    whole = area_density(counts_per_run(uniform_disc(rng, 30_000)[None, :], edges).sum(0), bin_measure("pipe", edges))
    assert np.all(np.abs(whole - 1) < 0.12)


def clustered_experiment(rng, runs=40, spread=0.1, within=0.08):
    """Runs with 1-16 bodies around a run-wise centre c ~ U(0.55 - spread, 0.55 + spread), bodies ~ N(c, within)."""
    counts = rng.integers(1, 17, runs)
    centres = rng.uniform(0.55 - spread, 0.55 + spread, runs)
    positions = np.full((runs, 16), np.nan)
    for r in range(runs):
        positions[r, :counts[r]] = rng.normal(centres[r], within, counts[r])
    return positions


def true_density(edges, spread=0.1, within=0.08):
    """Target of the pooled estimator: E_c[P(bin | c)] / E_c[P(0 <= r <= 1 | c)] per unit area fraction."""
    c = np.linspace(0.55 - spread, 0.55 + spread, 4001)[:, None]
    cdf = norm.cdf((edges[None, :] - c) / within)
    inside = (cdf[:, -1] - cdf[:, 0]).mean()
    return np.diff(cdf, axis=1).mean(axis=0) / inside / bin_measure("pipe", edges)


def coverage(rng, trials, method, resamples, *, runs=80, by_body=False):
    edges = bin_edges(10)
    truth = true_density(edges)
    covered = []
    for trial in range(trials):
        positions = clustered_experiment(rng, runs=runs)
        if by_body:   # the wrong unit: every body its own "run"
            positions = positions[np.isfinite(positions)][:, None]
        band = distribution_from_positions(positions[None], positions, domain_kind="pipe", bins=10, method=method,
                                           resamples=resamples, seed=trial)
        covered.append((band["density_low"].values[0] <= truth) & (truth <= band["density_high"].values[0]))
    well_populated = truth * bin_measure("pipe", edges) > 0.06       # >= ~40 bodies expected per experiment
    return np.array(covered)[:, well_populated].mean()


def test_cluster_bootstrap_band_covers_the_truth_95_percent():
    """200 synthetic experiments of 80 runs whose bodies share a run-wise random centre (strong clustering).

    The empirical coverage of the 95% BCa band, pooled over the well-populated bins, must lie within
    0.95 +- 0.046: three binomial standard errors sqrt(0.95 * 0.05 / 200) = 0.0154 of a single bin
    over 200 experiments (pooling correlated bins lowers the variance, so this is conservative).
    Measured with 1000 experiments: coverage 0.918 at 20 runs, 0.938 at 40, 0.943 at 80, 0.945 at
    160 (BCa; percentile within 0.005 of it), so few-run campaigns get slightly narrow bands.
    Resampling bodies instead of runs ignores the clustering: its coverage (about 0.8) must fall
    below the tolerance band, which shows that the test tells a right band from a wrong one.
    """
    rng = np.random.default_rng(2024)
    assert abs(coverage(rng, 200, "bca", 1000) - 0.95) < 0.046
    assert coverage(rng, 200, "percentile", 400, by_body=True) < 0.95 - 0.046


def test_percentile_band_covers_the_truth():
    """The percentile method on 100 experiments: coverage within 0.95 +- 0.065 (three binomial sigma)."""
    rng = np.random.default_rng(99)
    assert abs(coverage(rng, 100, "percentile", 500) - 0.95) < 0.065


def test_relative_to_initial_is_one_at_the_inlet_and_bands_bracket_the_estimate(tmp_path):
    rng = np.random.default_rng(8)
    times = np.linspace(0, 30, 61)
    runs = []
    for i in range(12):
        lateral, travel = migrating(times, uniform_disc(rng, 8, 0.85), 0.62, 5.0, mean_velocity())
        runs.append(run_dataset(times, lateral, travel, seed=i).expand_dims(run=[i]))
    ds = xr.concat(runs, dim="run", data_vars="all", coords="minimal", compat="override", join="exact")
    dist = radial_distribution(ds, sections_at=[0.0, 0.02], times=[30.0], bins=10, resamples=300)
    inlet = dist["relative"].sel(section=0).values
    np.testing.assert_allclose(inlet[np.isfinite(inlet)], 1.0)
    for name in ("density", "relative"):
        estimate, low, high = (dist[name + s].values for s in ("", "_low", "_high"))
        ok = np.isfinite(estimate)
        assert np.isfinite(low[ok]).all() and np.isfinite(high[ok]).all()
        assert np.all(low[ok] <= estimate[ok] + 1e-12) and np.all(estimate[ok] <= high[ok] + 1e-12)
    late = dist["density"].isel(section=2).values
    assert dist["bin_centre"].values[np.argmax(late)] == pytest.approx(0.65)   # piled up at r/R = 0.62
    assert list(dist["section_kind"].values) == ["L", "L", "time"]
    assert int(dist["bodies"].isel(section=0)) == 96


def test_band_narrows_like_one_over_root_runs():
    """Mean band width against run count on a log-log plot has slope -1/2 within 0.2."""
    rng = np.random.default_rng(17)
    positions = clustered_experiment(rng, runs=64)
    dist = distribution_from_positions(positions[None], positions, domain_kind="pipe", bins=10, method="percentile",
                                       resamples=300)
    curve = band_width_curve(dist, subsamples=6, seed=1)
    runs, width = curve["runs"].values, curve.isel(section=0).values
    slope = np.polyfit(np.log(runs), np.log(width), 1)[0]
    assert list(runs) == [4, 8, 16, 32, 64]
    assert slope == pytest.approx(-0.5, abs=0.2)
