"""Analytical laminar solutions: start from rest, reach the textbook steady profiles."""

import numpy as np
import pytest

from solver import laminar

NU, F, W, R = 1e-6, 5e-3, 2e-3, 1e-3


def test_channel_startup_from_rest_to_poiseuille():
    y = np.linspace(0, W, 41)
    assert np.max(np.abs(laminar.channel_velocity(y, 0.0, width=W, kinematic_viscosity=NU, body_force=F))) < 1e-6 * F * W**2 / NU
    late = laminar.channel_velocity(y, 50.0, width=W, kinematic_viscosity=NU, body_force=F)
    np.testing.assert_allclose(late, F * y * (W - y) / (2 * NU), atol=1e-12)
    # early on, the core accelerates freely: u = f t away from the walls
    assert laminar.channel_velocity(np.array([W / 2]), 1e-3, width=W, kinematic_viscosity=NU, body_force=F)[0] == pytest.approx(F * 1e-3, rel=1e-6)


def test_couette_startup_and_steady():
    y = np.linspace(0, W, 21)
    u = laminar.channel_velocity(y, 100.0, width=W, kinematic_viscosity=NU, body_force=0.0, top_velocity=2.0, bottom_velocity=-1.0)
    np.testing.assert_allclose(u, -1.0 + 3.0 * y / W, atol=1e-9)
    # early on, the moving wall's boundary layer is Stokes' first problem: u = U erfc((w - y) / (2 sqrt(nu t)))
    from scipy.special import erfc

    t = 1e-3
    early = laminar.channel_velocity(y, t, width=W, kinematic_viscosity=NU, body_force=0.0, top_velocity=2.0)
    np.testing.assert_allclose(early, 2.0 * erfc((W - y) / (2 * np.sqrt(NU * t))), atol=1e-6)


def test_pipe_startup_from_rest_to_hagen_poiseuille():
    r = np.linspace(0, R, 21)
    assert np.max(np.abs(laminar.pipe_velocity(r, 0.0, radius=R, kinematic_viscosity=NU, body_force=F))) < 1e-5 * F * R**2 / NU
    np.testing.assert_allclose(laminar.pipe_velocity(r, 50.0, radius=R, kinematic_viscosity=NU, body_force=F),
                               F * (R**2 - r**2) / (4 * NU), rtol=1e-9, atol=1e-15)


def test_square_duct_centre_and_walls():
    centre = laminar.duct_velocity(W / 2, W / 2, width=W, kinematic_viscosity=NU, body_force=F)
    assert centre / (F * (W / 2) ** 2 / NU) == pytest.approx(0.2947, abs=1e-4)  # White, Viscous Fluid Flow
    walls = laminar.duct_velocity(np.array([0.0, W, W / 3]), np.array([W / 3, W / 2, 0.0]), width=W,
                                  kinematic_viscosity=NU, body_force=F)
    assert np.max(np.abs(walls)) < 1e-9 * centre
