"""Dimensionless groups against hand computation from the paper's definitions (§3.2, §3.4)."""

import numpy as np
import pytest
import xarray as xr

from analysis import dimensionless

from .synthetic import TABLE3, mean_velocity, run_dataset


def table3_run():
    times = np.array([0.0, 1.0])
    return run_dataset(times, np.full((2, 1), 0.5), np.array([[0.0], [1.0]]))


def test_distance_is_the_papers_L():
    """L = (a/R)(a v rho/mu)(l/R), v = (a/R)^2 V, typed out term by term for Table 3 at l = 885 R."""
    ds = table3_run()
    a, R, rho, mu = TABLE3["body_radius"], TABLE3["radius"], TABLE3["density"], TABLE3["viscosity"]
    V = mean_velocity()
    l = 885 * R
    v = (a / R) ** 2 * V
    expected = (a / R) * (a * v * rho / mu) * (l / R)
    assert float(dimensionless.dimensionless_distance(ds, l).squeeze()) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.69, abs=0.01)   # Segre-Silberberg's last section lies ~5 m down a 5.6 mm pipe
    assert float(dimensionless.travel_at_distance(ds, expected).squeeze()) == pytest.approx(l, rel=1e-12)


def test_t_star_uses_the_reynolds_length():
    """t* = t V / (2R) in a pipe, t V / w in a channel (the paper's §4.6 definition)."""
    pipe = table3_run()
    V = mean_velocity()
    assert dimensionless.dimensionless_time(pipe).values[-1] == pytest.approx(1.0 * V / (2 * TABLE3["radius"]))
    channel = run_dataset([0.0, 2.0], np.full((2, 1), 0.4), np.zeros((2, 1)), domain="channel", width=2e-3,
                          reynolds=12.75)
    Vc = mean_velocity(domain="channel", width=2e-3, reynolds=12.75)
    assert dimensionless.dimensionless_time(channel).values[-1] == pytest.approx(2.0 * Vc / 2e-3)
    assert dimensionless.lateral_label(channel) == "y/w"


def test_ellipsoid_size_is_volume_equivalent():
    ds = run_dataset([0.0, 1.0], np.full((2, 1), 0.5), np.zeros((2, 1)), body_radius=np.array([[1e-4, 2e-4, 4e-4]]),
                     shapes="ellipsoid")
    assert float(dimensionless.body_size(ds).squeeze()) == pytest.approx(2e-4, rel=1e-12)


def test_missing_attribute_is_named():
    ds = table3_run()
    del ds.attrs["viscosity"]
    with pytest.raises(KeyError, match="viscosity"):
        dimensionless.dimensionless_distance(ds, 1.0)
    with pytest.raises(KeyError, match="lateral_variable"):
        dimensionless.lateral_position(xr.Dataset(attrs={"domain_kind": "pipe"}))
