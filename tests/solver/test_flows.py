"""Laminar flows against their analytical solutions (paper section 3.1), at about 20 markers across."""

import dataclasses

import numpy as np
import pytest

from solver import ChannelDomain, FluidConfig, Simulation, SimulationConfig, TimeConfig
from ensemble.estimate import steps
from solver.geometry import velocity_at
from solver.integrator import EVALUATIONS_PER_STEP
from solver.validation import POISEUILLE_TIMES, error_table, minimal_periodic_extent, pipe_poiseuille_config, transient_poiseuille_config


@pytest.mark.parametrize("kernel", ["cubic_spline", "wendland_c2"])
def test_transient_plane_poiseuille_table1(kernel, device):
    """Start-up from rest with Table 1's parameters, 20 markers across: RMS error over all fluid
    markers below 2% of the analytical maximum at that time, at every sample time up to steady
    state (t = 2 s, nu t / w^2 = 0.5), with either kernel (FluidConfig.kernel). Measured: 0.66,
    0.44, 0.33, 0.31, 0.32 % with the cubic spline; 0.84, 0.69, 0.93, 1.35, 1.65 % with Wendland
    C2, whose steady profile runs 2.3% fast (least-squares v / v_exact at t = 2 s; the spline's
    0.3%): on the initial lattice at h = 1.4 dx the viscous term of Eq. 6 sums to 0.982 of the
    Laplacian with Wendland C2 and to 1.005 with the spline, so the fluid flows as if 2% less viscous."""
    base = transient_poiseuille_config(markers_across=20)
    config = base.replace(fluid=dataclasses.replace(base.fluid, kernel=kernel))
    table = error_table(config, POISEUILLE_TIMES, device=device)
    assert list(table.time) == pytest.approx(list(POISEUILLE_TIMES))
    assert table.error_over_max_now.max() < 0.02, table.to_string()


def test_transient_plane_poiseuille_with_adams_bashforth(device):
    """The same start-up to t = 0.5 s with the one-evaluation Adams-Bashforth scheme
    (solver.integrator): within 0.05 percentage points of the midpoint rule's errors (0.66, 0.44,
    0.33 %). Its viscous limit is 0.7 of 3/11 of the midpoint rule's (solver.integrator), and this
    slow viscous flow's step is the viscous one: 2.7 times the steps (1070 against 395), so 35% more
    evaluations (1070 against 790). The scheme pays only where the acoustic limit binds (migration runs)."""
    base = transient_poiseuille_config(markers_across=20, end_time=0.5)
    config = base.replace(time=dataclasses.replace(base.time, integrator="adams_bashforth3"))
    table = error_table(config, POISEUILLE_TIMES[:3], device=device)
    assert list(table.time) == pytest.approx(list(POISEUILLE_TIMES[:3]))
    np.testing.assert_allclose(table.error_over_max_now.values, [0.0066, 0.0044, 0.0033], rtol=0, atol=5e-4,
                               err_msg=table.to_string())
    assert table.attrs["steps"] * EVALUATIONS_PER_STEP["adams_bashforth3"] <= 1.4 * steps(base) * EVALUATIONS_PER_STEP["midpoint"]


def test_steady_pipe_poiseuille(device):
    """Pipe flow from rest, 20 markers across the diameter, compared at t = 1 s (the start-up
    transient is below 0.3% there) with the Hagen-Poiseuille parabola itself: RMS below 3% of u_max."""
    config = pipe_poiseuille_config(markers_across=20, end_time=1.0)
    sim = Simulation(config, device=device)
    sim.run()
    fluid = sim.fluid_state()
    parabola = velocity_at(config, fluid["x"].astype(float), np.inf)
    err = fluid["v"].astype(float)
    err[:, 0] -= parabola
    rms = np.sqrt(np.mean(np.sum(err**2, axis=1)))
    assert rms / parabola.max() < 0.03


def test_plane_couette_linear(device):
    """Top wall sliding at U, no body force, from rest; at t = 0.6 s (transient 0.3% of U) the
    profile is linear: RMS deviation from U y / w below 2% of U."""
    width, n = 1e-3, 16
    dx = width / n
    periodic = minimal_periodic_extent(dx, 1.4)
    config = SimulationConfig(
        domain=ChannelDomain(width=width, length=periodic, depth=periodic, top_wall_velocity=1e-3),
        fluid=FluidConfig(density=1000.0, viscosity=1e-3), spacing=dx,
        time=TimeConfig(end_time=0.6, sample_interval=0.3),
    )
    sim = Simulation(config, device=device)
    ds = sim.run()
    fluid = sim.fluid_state()
    y = fluid["x"][:, 1].astype(float)
    err = fluid["v"].astype(float)
    err[:, 0] -= 1e-3 * y / width
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) / 1e-3 < 0.02
    assert ds.analytic_velocity_profile.isel(time=-1).values == pytest.approx(1e-3 * ds.profile_coordinate.values / width, abs=5e-6)
