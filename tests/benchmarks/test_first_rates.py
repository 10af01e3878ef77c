"""benchmarks/first_rates.py's round-off scale: the one-ulp move of the fluid's positions."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from first_rates import moved_by_one_ulp  # noqa: E402


def test_fluid_coordinates_move_by_exactly_one_float32_ulp_both_ways_and_the_rest_stay():
    rng = np.random.default_rng(5)
    x = rng.uniform(-6e-3, 2e-2, (1000, 3)).astype(np.float32)
    fluid = rng.random(1000) < 0.7
    moved = moved_by_one_ulp(x, fluid)
    assert moved.dtype == np.float32
    up = moved[fluid] == np.nextafter(x[fluid], np.float32(np.inf))
    down = moved[fluid] == np.nextafter(x[fluid], np.float32(-np.inf))
    assert np.all(up | down)
    assert 0.4 < up.mean() < 0.6
    np.testing.assert_array_equal(moved[~fluid], x[~fluid])
