"""SPH building blocks evaluated through Warp: the kernels (the cubic spline of Eq. 1 and Wendland C2)
and the Tait law of Eq. 7."""

import dataclasses
import math

import numpy as np
import pytest
import warp as wp

from solver import SimulationConfig
from solver.kernels import sph
from solver.simulation import sph_params
from solver.validation import transient_poiseuille_config


@wp.kernel
def _evaluate(r: wp.array(dtype=float), params: sph.SPHParams, w: wp.array(dtype=float), grad: wp.array(dtype=wp.vec3),
              p: wp.array(dtype=float), rho_back: wp.array(dtype=float)):
    i = wp.tid()
    w[i] = sph.kernel_value(r[i], params)
    grad[i] = sph.kernel_gradient(wp.vec3(r[i], 0.0, 0.0), r[i], params)
    rho = params.rho0 * (0.98 + 0.04 * float(i) / float(r.shape[0]))
    p[i] = sph.tait_pressure(rho, params)
    rho_back[i] = sph.tait_density(p[i], params)


def _run(config: SimulationConfig, r: np.ndarray, device):
    params = sph_params(config)
    n = len(r)
    out = [wp.zeros(n, dtype=float, device=device), wp.zeros(n, dtype=wp.vec3, device=device),
           wp.zeros(n, dtype=float, device=device), wp.zeros(n, dtype=float, device=device)]
    wp.launch(_evaluate, dim=n, inputs=[wp.array(r.astype(np.float32), dtype=float, device=device), params, *out],
              device=device)
    return params, [a.numpy() for a in out]


KERNELS = ("cubic_spline", "wendland_c2")


def with_kernel(config: SimulationConfig, kernel: str) -> SimulationConfig:
    """``config`` with FluidConfig.kernel set to ``kernel``."""
    return config.replace(fluid=dataclasses.replace(config.fluid, kernel=kernel))


@pytest.fixture(scope="module")
def config():
    return transient_poiseuille_config()


#: W(0) h^3 of each kernel: (2^3 - 4) / (4 pi) for the spline, 21 / (16 pi) for Wendland C2.
PEAK = {"cubic_spline": 1 / math.pi, "wendland_c2": 21 / (16 * math.pi)}


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_normalised_and_compact(config, kernel, device):
    """W(0) is the kernel's peak, W is 0 from 2h on, and 4 pi int_0^2h W r^2 dr = 1 within 1e-4
    (trapezoidal rule over 4401 Warp-evaluated values; measured within 1e-7 for both kernels)."""
    config = with_kernel(config, kernel)
    h = config.smoothing_length
    r = np.linspace(0, 2.2 * h, 4401)
    params, (w, _, _, _) = _run(config, r, device)
    assert w[0] == pytest.approx(PEAK[kernel] / h**3, rel=1e-5)
    assert np.all(w[r >= 2 * h * (1 + 1e-6)] == 0)
    integral = np.trapezoid(4 * np.pi * r**2 * w, r)
    assert integral == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_gradient_is_derivative(config, kernel, device):
    """grad W along x_ab = (r, 0, 0) equals the central difference of W(r) at 3001 r in [0.05, 1.95] h,
    within 0.2% plus 0.1% of the gradient's maximum. Measured: at most 0.15% (spline) and 0.11%
    (Wendland C2) where |grad W| exceeds 1% of its maximum, and 0.03% of the maximum anywhere."""
    config = with_kernel(config, kernel)
    h = config.smoothing_length
    r = np.linspace(0.05 * h, 1.95 * h, 3001)
    _, (w, grad, _, _) = _run(config, r, device)
    np.testing.assert_allclose(grad[1:-1, 0], np.gradient(w, r)[1:-1], rtol=2e-3, atol=1e-3 * np.max(np.abs(grad[:, 0])))
    assert np.all(grad[:, 1:] == 0)


def test_wendland_gradient_is_finite_where_markers_meet(config, device):
    """Wendland C2's gradient has no division by r: at r = 0 (x_ab = 0) it is exactly zero, and at
    r = 1e-12 h it is finite and -5 W_norm r / h^2, the limit of x_ab dW/dr / r (the cubic spline's
    x_ab dW/dr / r is 0/0 at r = 0)."""
    config = with_kernel(config, "wendland_c2")
    h = config.smoothing_length
    params, (_, grad, _, _) = _run(config, np.array([0.0, 1e-12 * h]), device)
    assert np.all(np.isfinite(grad))
    assert np.all(grad[0] == 0)
    assert grad[1, 0] == pytest.approx(-5 * params.kernel_norm * 1e-12 * h / h**2, rel=1e-5)
    assert np.all(grad[1, 1:] == 0)


#: sum_b W_ab dx^3 - 1 on the simple cubic lattice at h = 1.4 dx, as measured (float32 W). Wendland C2
#: overshoots more: at the same support its peak is higher (PEAK), so it is narrower.
LATTICE_SUM_ERROR = {"cubic_spline": -1.034e-3, "wendland_c2": 4.541e-3}


@pytest.mark.parametrize("kernel", KERNELS)
def test_lattice_sum_of_kernel_is_one(config, kernel, device):
    """On the initial lattice (h = 1.4 dx), sum_b W_ab V_b reproduces a constant within 0.5%:
    -0.10% for the cubic spline and +0.45% for Wendland C2 (LATTICE_SUM_ERROR, to 1e-5)."""
    config = with_kernel(config, kernel)
    dx = config.spacing
    g = np.arange(-4, 5) * dx
    r = np.sqrt(sum(c**2 for c in np.meshgrid(g, g, g, indexing="ij"))).ravel()
    _, (w, _, _, _) = _run(config, r, device)
    error = np.sum(w.astype(np.float64)) * dx**3 - 1
    assert abs(error) < 5e-3
    assert error == pytest.approx(LATTICE_SUM_ERROR[kernel], abs=1e-5)


#: The viscous term of Eq. 6 on the same lattice as a Laplacian, sum_b V_b 2 (x_ab . grad_a W_ab) /
#: (r^2 + epsilon h^2) (u_a - u_b) for u = y^2, over its exact value 2, as measured: Wendland C2 falls
#: 1.8% short where the spline overshoots 0.5%, which is why its Poiseuille flow runs 2% fast
#: (tests/solver/test_flows.py).
LATTICE_LAPLACIAN = {"cubic_spline": 1.0053, "wendland_c2": 0.9817}


@pytest.mark.parametrize("kernel", KERNELS)
def test_lattice_laplacian_of_viscous_term(config, kernel, device):
    """The Morris Laplacian of Eq. 6 on the initial lattice (h = 1.4 dx) at marker a = 0, from the
    Warp gradient: LATTICE_LAPLACIAN, to 1e-4."""
    config = with_kernel(config, kernel)
    dx, eps_h2 = config.spacing, config.fluid.viscous_regularisation * config.smoothing_length**2
    g = np.arange(-4, 5) * dx
    x, y, z = (c.ravel() for c in np.meshgrid(g, g, g, indexing="ij"))
    r = np.sqrt(x**2 + y**2 + z**2)
    others = r > 0
    r, y = r[others], y[others]
    _, (_, grad, _, _) = _run(config, r, device)
    x_dot_grad = r * grad[:, 0].astype(np.float64)  # grad_a W is along x_ab, here (r, 0, 0)
    laplacian = np.sum(dx**3 * 2 * x_dot_grad / (r**2 + eps_h2) * (0 - y**2))
    assert laplacian / 2 == pytest.approx(LATTICE_LAPLACIAN[kernel], abs=1e-4)


def test_tait_equation_of_state(config, device):
    params, (_, _, p, rho_back) = _run(config, np.zeros(101), device)
    rho = config.fluid.density * (0.98 + 0.04 * np.arange(101) / 101)
    c2 = config.sound_speed**2
    np.testing.assert_allclose(p, c2 * config.fluid.density / 7 * ((rho / config.fluid.density) ** 7 - 1), rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(rho_back, rho, rtol=1e-6)


def _all_pairs_rates(sim) -> tuple[np.ndarray, np.ndarray]:
    """drho/dt and dv/dt of every marker from Eqs. 4-6 and 10-11, with the density diffusion term and
    the config's kernel, summed over all pairs in float64 (no cells, no stencil): the unoptimised
    reference for the cell-list kernels."""
    s, cfg = sim.state(), sim.config
    p = sph_params(cfg)
    x, v, rho, m = (s[k].astype(np.float64) for k in ("x", "v", "rho", "mass"))
    pressure = cfg.sound_speed**2 * cfg.fluid.density / p.gamma * ((rho / p.rho0) ** p.gamma - 1) + p.background_pressure
    d = x[:, None, :] - x[None, :, :]
    d -= np.asarray(cfg.domain.size) * np.round(d / np.asarray(cfg.domain.size))
    r = np.linalg.norm(d, axis=2)
    q = r / p.h
    if cfg.fluid.kernel == "wendland_c2":
        w = (1 - q / 2).clip(0) ** 4 * (2 * q + 1) * p.kernel_norm
        dw = -5 * q * (1 - q / 2).clip(0) ** 3 * p.kernel_norm  # dW/dq
    else:
        t1, t2 = (1 - q).clip(0), (2 - q).clip(0)
        w = (t2**3 - 4 * t1**3) * p.kernel_norm
        dw = (-3 * t2**2 + 12 * t1**2) * p.kernel_norm
    np.fill_diagonal(r, 1.0)
    grad = d * (dw / (p.h * r))[..., None]
    np.fill_diagonal(w, 0.0)
    rho_bar = 0.5 * (rho[:, None] + rho[None, :])
    t = v + p.xsph * np.einsum("ij,ijk->ik", m[None, :] / rho_bar * w, v[None, :, :] - v[:, None, :])
    dt_ab = t[:, None, :] - t[None, :, :]
    drho = rho * np.einsum("j,ijk,ijk->i", m / rho, dt_ab, grad)
    x_dot_grad = np.einsum("ijk,ijk->ij", d, grad)
    fluid_pair = (s["kind"][:, None] == sph.FLUID) & (s["kind"][None, :] == sph.FLUID)
    brookshaw = fluid_pair * (m / rho)[None, :] * (rho[None, :] - rho[:, None]) * x_dot_grad
    drho -= 2 * p.density_diffusion * np.sum(brookshaw / (r**2 + p.eps_h2), axis=1)
    viscous = m[None, :] * 2 * p.viscosity * x_dot_grad / (rho_bar**2 * (r**2 + p.eps_h2))
    vab = v[:, None, :] - v[None, :, :]
    pressure_term = m[None, :] * (pressure[:, None] / rho[:, None] ** 2 + pressure[None, :] / rho[None, :] ** 2)
    dv = np.einsum("ij,ijk->ik", viscous, vab) - np.einsum("ij,ijk->ik", pressure_term, grad)
    return drho, dv + np.asarray(cfg.body_force)


DX = 1e-4


def _jittered_box(cells, smoothing_ratio, density_diffusion=0.0, kernel="cubic_spline") -> SimulationConfig:
    """A periodic box of ``cells`` spacings per axis, fluid jittered by 0.2 dx, for the all-pairs comparisons."""
    from solver import BoxDomain, FluidConfig, TimeConfig

    return SimulationConfig(domain=BoxDomain(size=tuple(c * DX for c in cells)), spacing=DX, jitter=0.2, seed=5,
                            smoothing_ratio=smoothing_ratio,
                            fluid=FluidConfig(reference_velocity=1e-2, density_diffusion=density_diffusion,
                                              kernel=kernel),
                            body_force=(0.1, 0.0, 0.0),
                            time=TimeConfig(end_time=1e-3, sample_interval=1e-3))


def _assert_rates_match_all_pairs(sim) -> None:
    """The drho/dt and dv/dt the kernels left in ``sim`` equal _all_pairs_rates to float32 round-off."""
    m = sim.markers
    ids = m.marker_id.numpy()
    drho, dv = np.empty(sim.marker_count), np.empty((sim.marker_count, 3))
    drho[ids], dv[ids] = m.drho_dt.numpy(), m.dv_dt.numpy()
    drho_ref, dv_ref = _all_pairs_rates(sim)
    np.testing.assert_allclose(drho, drho_ref, rtol=0, atol=5e-6 * np.abs(drho_ref).max())
    np.testing.assert_allclose(dv, dv_ref, rtol=0, atol=5e-6 * np.abs(dv_ref).max())


@pytest.mark.parametrize("reach, smoothing_ratio, cells, density_diffusion, kernel", [
    (1, 1.4, (9, 10, 11), 0.0, "cubic_spline"), (2, 1.4, (9, 10, 11), 0.0, "cubic_spline"),
    (3, 1.4, (9, 10, 11), 0.0, "cubic_spline"), (2, 2.0, (13, 14, 15), 0.0, "cubic_spline"),
    (2, 1.4, (9, 10, 11), 0.1, "cubic_spline"), (2, 1.4, (9, 10, 11), 0.1, "wendland_c2")])
def test_cell_list_rates_match_all_pairs_to_float32_roundoff(reach, smoothing_ratio, cells, density_diffusion, kernel,
                                                             device):
    """The optimised rates (cell-sorted markers, trimmed stencils, pressure once per marker) equal a
    float64 all-pairs sum of the same equations to float32 round-off, for a jittered periodic box
    with random velocities and densities, at h = 1.4 dx and at h = 2 dx (about 270 neighbours),
    with the density diffusion term, and with the Wendland C2 kernel."""
    from solver import Simulation

    config = _jittered_box(cells, smoothing_ratio, density_diffusion, kernel)
    sim = Simulation(config, device=device, neighbour_reach=reach)
    rng = np.random.default_rng(1)
    sim.set_fluid_velocities(rng.normal(0, 1e-2, (sim.fluid_count, 3)))
    sim.markers.rho.assign((sim.markers.rho.numpy() * (1 + rng.uniform(-0.01, 0.01, sim.marker_count))).astype(np.float32))
    sim.integrator.sort()
    sim.integrator.evaluate_rates()
    _assert_rates_match_all_pairs(sim)


def test_midpoint_rates_across_periodic_faces_match_all_pairs(device):
    """At the midpoint stage markers have moved since they were binned and some have crossed a
    periodic face: the rates (each stencil segment with one periodic image) still equal the float64
    all-pairs sums at the moved positions. Every marker is moved by (0.04, 0, -0.03) supports, as a
    half step of a fast flow, through the integrator's own stage."""
    from solver import Simulation

    config = _jittered_box((9, 10, 11), 1.4)
    sim = Simulation(config, device=device)
    rng = np.random.default_rng(2)
    sim.set_fluid_velocities(rng.normal(0, 1e-2, (sim.fluid_count, 3)))
    m, integrator = sim.markers, sim.integrator
    x = m.x.numpy()
    size = np.array(sim.cells.grid.extent)
    near_top, near_bottom = x[:, 0] > size[0] - 0.6 * DX, x[:, 2] < 0.6 * DX
    x[near_top, 0] = size[0] - rng.uniform(0.01, 0.08, near_top.sum()) * DX   # within the shift of the faces
    x[near_bottom, 2] = rng.uniform(0.01, 0.06, near_bottom.sum()) * DX
    m.x.assign(x)
    integrator.sort()
    for start, now in ((m.x0, m.x), (m.v0, m.v), (m.rho0, m.rho)):
        wp.copy(start, now)
    m.drho_dt.zero_()
    m.dv_dt.zero_()
    dt = 1e-4
    shift = np.array([0.04, 0.0, -0.03]) * config.kernel_support
    m.transport_velocity.assign(np.tile(shift / dt, (sim.marker_count, 1)).astype(np.float32))
    integrator.set_time_step(dt)
    integrator.advance_stage(1.0, last_stage=False)
    x = m.x.numpy()
    assert ((x[:, 0] >= size[0]) | (x[:, 2] < 0)).sum() > 100, "markers must have crossed the faces"
    integrator.evaluate_rates()
    _assert_rates_match_all_pairs(sim)


def _rates_at_rest(config: SimulationConfig, rho_of_x, device):
    """drho/dt of each fluid marker, with its position, for a fluid at rest whose density is
    ``rho_of_x(x)`` [kg/m^3]: at rest Eq. 4 gives zero, so what remains is the diffusion term."""
    from solver import Simulation

    sim = Simulation(config, device=device)
    m = sim.markers
    fluid = m.kind.numpy() == sph.FLUID
    rho = m.rho.numpy()
    rho[fluid] = rho_of_x(m.x.numpy()[fluid].astype(np.float64))
    m.rho.assign(rho.astype(np.float32))
    sim.integrator.sort()
    sim.integrator.evaluate_rates()
    fluid = m.kind.numpy() == sph.FLUID  # the sort reordered the markers
    return sim, m.x.numpy()[fluid].astype(np.float64), m.drho_dt.numpy()[fluid].astype(np.float64)


def test_density_diffusion_is_delta_h_c_times_the_laplacian_of_density(device):
    """On a lattice at rest with rho = rho_0 (1 + eps cos k x), the Molteni-Colagrossi term is
    delta h c_s nabla^2 rho = -delta h c_s k^2 eps rho_0 cos k x: the projection on cos k x within
    1% (k h = 0.27, 32 spacings a wavelength) and no marker off the cosine by more than 4% of its
    amplitude."""
    from solver import BoxDomain, FluidConfig, TimeConfig

    config = SimulationConfig(domain=BoxDomain(size=(32 * DX, 9 * DX, 9 * DX)), spacing=DX,
                              fluid=FluidConfig(reference_velocity=1e-2, density_diffusion=0.1),
                              time=TimeConfig(end_time=1e-3, sample_interval=1e-3))
    k, eps, rho0 = 2 * np.pi / config.domain.size[0], 0.01, config.fluid.density
    _, x, drho = _rates_at_rest(config, lambda x: rho0 * (1 + eps * np.cos(k * x[:, 0])), device)
    expected = -0.1 * config.smoothing_length * config.sound_speed * k**2 * eps * rho0 * np.cos(k * x[:, 0])
    assert np.sum(drho * expected) / np.sum(expected**2) == pytest.approx(1.0, abs=0.01)
    assert np.abs(drho - expected).max() < 0.04 * np.abs(expected).max()


def test_density_diffusion_moves_no_volume_and_none_through_walls(device):
    """The term is antisymmetric over fluid pairs and leaves walls out: in a walled channel at rest
    with random densities, sum_i V_i drho_i/dt = 0 to float32 round-off of the sum of |V_i drho_i/dt|,
    while the rates themselves are far from zero."""
    from solver import ChannelDomain, FluidConfig, TimeConfig

    config = SimulationConfig(domain=ChannelDomain(width=12 * DX, length=9 * DX, depth=9 * DX), spacing=DX,
                              fluid=FluidConfig(reference_velocity=1e-2, density_diffusion=0.1),
                              time=TimeConfig(end_time=1e-3, sample_interval=1e-3))
    rng = np.random.default_rng(4)
    sim, _, drho = _rates_at_rest(config, lambda x: 1000.0 * (1 + rng.uniform(-0.01, 0.01, len(x))), device)
    m = sim.markers
    fluid = m.kind.numpy() == sph.FLUID
    volume_rate = m.mass.numpy()[fluid] / m.rho.numpy()[fluid] * drho
    assert (m.kind.numpy() == sph.WALL).sum() > 0
    assert np.abs(drho).max() > 1e-3 * 0.1 * config.smoothing_length * config.sound_speed * 1000.0 / DX**2
    assert abs(volume_rate.sum()) < 1e-5 * np.abs(volume_rate).sum()
