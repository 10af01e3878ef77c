"""Physical invariants in a fully periodic box: momentum conservation, viscous decay of a shear wave
and the damping of a sound wave by density diffusion."""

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


def _sound_wave_energy_history(density_diffusion: float, device, steps=300, every=50):
    """Acoustic energy 1/2 sum_i V_i (c_s^2 rho'^2 / rho_0 + rho_0 |v|^2) of a standing sound wave
    rho = rho_0 (1 + 1e-3 cos k x) in a box of 32 x 9 x 9 spacings, over its initial value, every
    ``every`` steps (times [s], ratios); density re-initialisation off so that only Eq. 4 acts."""
    config = SimulationConfig(
        domain=BoxDomain(size=(32 * DX, 9 * DX, 9 * DX)), spacing=DX,
        fluid=FluidConfig(reference_velocity=1e-2, density_diffusion=density_diffusion),
        time=TimeConfig(end_time=1.0, sample_interval=1.0, density_reinit_interval=10**9))
    sim = Simulation(config, device=device)
    k, rho0, c = 2 * np.pi / config.domain.size[0], config.fluid.density, config.sound_speed
    sim.markers.rho.assign((rho0 * (1 + 1e-3 * np.cos(k * sim.markers.x.numpy()[:, 0]))).astype(np.float32))

    def energy():
        s = sim.fluid_state()
        rho, v = s["rho"].astype(float), s["v"].astype(float)
        return 0.5 * np.sum(rho0 * DX**3 / rho * (c**2 * (rho - rho0) ** 2 / rho0 + rho0 * np.sum(v * v, axis=1)))

    e0, history = energy(), []
    for n in range(1, steps + 1):
        sim.step()
        if n % every == 0:
            history.append((sim.time, energy() / e0))
    return config, k, np.array(history)


def test_density_diffusion_damps_a_sound_wave_at_delta_h_c_k2(device):
    """With diffusion D = delta h c_s in Eq. 4 the linear sound wave obeys rho_tt = c^2 rho_xx +
    D rho_xxt, so its energy decays faster by exp(-D k^2 t) than the same wave without the term
    (viscosity and the scheme's own damping cancel in the ratio). Over 300 steps (3.3 periods,
    k h = 0.27) the measured extra decay rate is within 6% of D k^2."""
    config, k, plain = _sound_wave_energy_history(0.0, device)
    _, _, damped = _sound_wave_energy_history(0.1, device)
    t = damped[:, 0]
    np.testing.assert_allclose(plain[:, 0], t, rtol=1e-3)
    rate = -np.log(damped[-1, 1] / plain[-1, 1]) / t[-1]
    assert rate == pytest.approx(0.1 * config.smoothing_length * config.sound_speed * k**2, rel=0.06)
    assert np.all(np.diff(damped[:, 1] / plain[:, 1]) < 0)
