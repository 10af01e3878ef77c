"""Section crossings: exact for straight-line trajectories, NaN where a body never gets there."""

import numpy as np
import pytest

from analysis import dimensionless, sections

from .synthetic import run_dataset


def straight_run(rng, bodies=6, samples=15):
    """Bodies at constant speeds drifting linearly in r/R, sampled at irregular times: s = s0 + k * travel."""
    times = np.sort(np.concatenate([[0.0], rng.uniform(0.0, 30.0, samples - 1)]))
    speed = rng.uniform(0.05, 0.3, bodies)
    start, slope = rng.uniform(0.2, 0.5, bodies), rng.uniform(-0.02, 0.04, bodies)
    travel = times[:, None] * speed[None, :]
    return run_dataset(times, start + slope * travel, travel), start, slope, travel[-1]


def test_first_crossing_is_exact_on_straight_lines():
    rng = np.random.default_rng(3)
    travel = np.cumsum(rng.uniform(0.1, 1.0, (4, 30)), axis=1)
    travel[:, 0] = 0.0
    values = 0.7 - 0.01 * travel
    target = rng.uniform(0.0, travel[:, -1])
    got = sections.first_crossing(travel, values, target)
    np.testing.assert_allclose(got, 0.7 - 0.01 * target, rtol=0, atol=1e-14)


def test_gaps_are_skipped_and_unreached_targets_are_nan():
    travel = np.array([[0.0, 1.0, np.nan, 3.0, np.nan]])
    values = 2.0 * travel + 1.0
    assert sections.first_crossing(travel, values, np.array([2.5]))[0] == pytest.approx(6.0, abs=1e-14)
    assert np.isnan(sections.first_crossing(travel, values, np.array([3.5]))[0])
    assert sections.first_crossing(travel, values, np.array([0.0]))[0] == 1.0


def test_first_of_several_crossings_is_taken():
    """A body that moves back and forth across the section counts where it first gets there."""
    travel = np.array([[0.0, 2.0, 1.0, 3.0]])
    values = np.array([[0.0, 0.2, 0.9, 0.3]])
    assert sections.first_crossing(travel, values, np.array([1.5]))[0] == pytest.approx(0.15, abs=1e-14)


def test_sections_in_L_are_exact_for_straight_trajectories():
    rng = np.random.default_rng(7)
    ds, start, slope, reach = straight_run(rng)
    ds = ds.expand_dims(run=1).assign_coords(run=[0])
    per_L = dimensionless.travel_at_distance(ds, 1.0).isel(run=0).values
    distances = np.array([0.0, 0.3, 1.0]) * float(np.min(reach / per_L))
    got = sections.lateral_at_sections(ds, list(distances) + [10 * float(np.max(reach / per_L))])
    expected = start[:, None] + slope[:, None] * per_L[:, None] * distances[None, :]
    np.testing.assert_allclose(got.isel(run=0).values[:, :3], expected, rtol=0, atol=1e-13)
    assert np.isnan(got.isel(run=0).values[:, 3]).all()


def test_times_interpolate_linearly():
    rng = np.random.default_rng(11)
    ds, start, slope, _ = straight_run(rng)
    ds = ds.expand_dims(run=1).assign_coords(run=[0])
    speed = ds["body_travel"].isel(run=0, time=-1).values / ds["time"].values[-1]
    at = sections.lateral_at_times(ds, [0.0, 12.345, 1e3]).isel(run=0).values
    np.testing.assert_allclose(at[:, 1], start + slope * speed * 12.345, rtol=0, atol=1e-13)
    np.testing.assert_allclose(at[:, 0], start, rtol=0, atol=1e-15)
    assert np.isnan(at[:, 2]).all()


def test_negative_sections_are_refused():
    rng = np.random.default_rng(0)
    ds = straight_run(rng)[0].expand_dims(run=1)
    with pytest.raises(ValueError, match="L >= 0"):
        sections.lateral_at_sections(ds, [-0.1])
