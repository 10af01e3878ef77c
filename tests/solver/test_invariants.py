"""Physical invariants in a fully periodic box: momentum conservation and viscous decay of a shear wave."""

import numpy as np
import pytest

from solver import BoxDomain, FluidConfig, Simulation, SimulationConfig, TimeConfig

DX = 1e-4


def box(ny=16, end_time=0.05, jitter=0.0, seed=0):
    return SimulationConfig(
        domain=BoxDomain(size=(9 * DX, ny * DX, 9 * DX)), spacing=DX,
        fluid=FluidConfig(density=1000.0, viscosity=1e-3, reference_velocity=1e-3),
        time=TimeConfig(end_time=end_time, sample_interval=end_time), jitter=jitter, seed=seed,
    )


def test_total_momentum_conserved_with_random_motion(device):
    """Pair forces are antisymmetric (Eqs. 5-6), so with no walls and no body force the total
    momentum stays at its initial value to float32 round-off, whatever the motion."""
    config = box(jitter=0.1, seed=3)
    sim = Simulation(config, device=device)
    rng = np.random.default_rng(1)
    v = rng.normal(0, 3e-4, (sim.fluid_count, 3))
    sim.set_fluid_velocities(v)
    s0 = sim.state()
    p0 = np.sum(s0["mass"][:, None] * s0["v"].astype(float), axis=0)
    for _ in range(40):
        sim.step()
    s1 = sim.state()
    p1 = np.sum(s1["mass"][:, None] * s1["v"].astype(float), axis=0)
    scale = np.sum(s0["mass"]) * 3e-4
    assert np.max(np.abs(p1 - p0)) < 1e-5 * scale
    assert np.sum(s1["mass"]) == pytest.approx(np.sum(s0["mass"]), rel=1e-12)


def test_shear_wave_decays_at_viscous_rate(device):
    """u_x = U sin(k y) decays as exp(-nu k^2 t); over one e-folding time the measured amplitude
    matches within 3%."""
    config = box(end_time=0.0648)
    sim = Simulation(config, device=device)
    ly = config.domain.size[1]
    k = 2 * np.pi / ly
    y0 = sim.fluid_state()["x"][:, 1].astype(float)
    v = np.zeros((sim.fluid_count, 3))
    v[:, 0] = 1e-3 * np.sin(k * y0)
    sim.set_fluid_velocities(v)
    sim.run()
    f = sim.fluid_state()
    y, u = f["x"][:, 1].astype(float), f["v"][:, 0].astype(float)
    amplitude = 2 * np.mean(u * np.sin(k * y))
    expected = 1e-3 * np.exp(-config.fluid.kinematic_viscosity * k**2 * sim.time)
    assert amplitude == pytest.approx(expected, rel=0.03)
