"""SPH building blocks evaluated through Warp: the cubic spline of Eq. 1 and the Tait law of Eq. 7."""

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


@pytest.fixture(scope="module")
def config():
    return transient_poiseuille_config()


def test_kernel_normalised_and_compact(config, device):
    h = config.smoothing_length
    r = np.linspace(0, 2.2 * h, 4401)
    params, (w, _, _, _) = _run(config, r, device)
    assert w[0] == pytest.approx(1 / (math.pi * h**3), rel=1e-5)  # (2^3 - 4) / (4 pi h^3)
    assert np.all(w[r >= 2 * h * (1 + 1e-6)] == 0)
    integral = np.trapezoid(4 * np.pi * r**2 * w, r)
    assert integral == pytest.approx(1.0, abs=1e-4)


def test_kernel_gradient_is_derivative(config, device):
    h = config.smoothing_length
    r = np.linspace(0.05 * h, 1.95 * h, 3001)
    _, (w, grad, _, _) = _run(config, r, device)
    np.testing.assert_allclose(grad[1:-1, 0], np.gradient(w, r)[1:-1], rtol=2e-3, atol=1e-3 * np.max(np.abs(grad[:, 0])))
    assert np.all(grad[:, 1:] == 0)


def test_lattice_sum_of_kernel_is_one(config):
    """On the initial lattice (h = 1.4 dx), sum_b W_ab V_b reproduces a constant within 0.5%."""
    dx, h = config.spacing, config.smoothing_length
    g = np.arange(-4, 5) * dx
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    q = np.sqrt(x**2 + y**2 + z**2) / h
    w = np.where(q < 1, (2 - q) ** 3 - 4 * (1 - q) ** 3, np.where(q < 2, (2 - q) ** 3, 0)) / (4 * np.pi * h**3)
    assert np.sum(w) * dx**3 == pytest.approx(1.0, abs=5e-3)


def test_tait_equation_of_state(config, device):
    params, (_, _, p, rho_back) = _run(config, np.zeros(101), device)
    rho = config.fluid.density * (0.98 + 0.04 * np.arange(101) / 101)
    c2 = config.sound_speed**2
    np.testing.assert_allclose(p, c2 * config.fluid.density / 7 * ((rho / config.fluid.density) ** 7 - 1), rtol=1e-4, atol=1e-9)
    np.testing.assert_allclose(rho_back, rho, rtol=1e-6)
