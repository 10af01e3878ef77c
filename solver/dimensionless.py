"""Velocity scales and Reynolds numbers of the domains, computed in one place.

Definitions (documented in README "Definitions"):

- pipe: Re = rho V_mean D / mu with D = 2R (Segre & Silberberg 1962; the paper's Re);
- plane channel: Re = rho V_mean w / mu with w the wall gap;
- square duct: Re = rho V_mean w / mu with w the side;
- V_mean is the cross-section average of the laminar profile driven by the body force f;
- dimensionless time t* = t V_mean / L with L the length of the Reynolds number (convective_time).
"""

from __future__ import annotations

import numpy as np

from . import laminar
from .config import BoxDomain, ChannelDomain, DuctDomain, FluidConfig, PipeDomain


def _duct_mean_coefficient() -> float:
    """V_mean / (f a^2 / nu) of a square duct of half side a: (1/3)[1 - (192/pi^5) sum_i odd tanh(i pi/2)/i^5]
    (White, Viscous Fluid Flow, Eq. 3-48 integrated over the section)."""
    i = np.arange(1, 200, 2)
    return (1 - 192 / np.pi**5 * np.sum(np.tanh(i * np.pi / 2) / i**5)) / 3


def laminar_max_velocity(domain, fluid: FluidConfig, body_force) -> float:
    """Largest |u| of the steady laminar flow of ``domain`` under ``body_force`` [m/s]."""
    f, nu = float(body_force[0]), fluid.kinematic_viscosity
    if isinstance(domain, ChannelDomain):
        y = np.linspace(0.0, domain.width, 2001)
        u = laminar.channel_velocity(
            y, np.inf, width=domain.width, kinematic_viscosity=nu, body_force=f,
            bottom_velocity=domain.bottom_wall_velocity, top_velocity=domain.top_wall_velocity,
        )
        return float(np.max(np.abs(u)))
    if isinstance(domain, PipeDomain):
        return abs(f) * domain.radius**2 / (4 * nu)
    if isinstance(domain, DuctDomain):
        return float(abs(laminar.duct_velocity(domain.width / 2, domain.width / 2, width=domain.width,
                                               kinematic_viscosity=nu, body_force=f)))
    if isinstance(domain, BoxDomain):
        return 0.0
    raise TypeError(f"unknown domain {domain!r}")


def laminar_mean_velocity(domain, fluid: FluidConfig, body_force) -> float:
    """Cross-section mean of the steady laminar x-velocity [m/s] (0 for a box)."""
    f, nu = float(body_force[0]), fluid.kinematic_viscosity
    if isinstance(domain, ChannelDomain):
        return f * domain.width**2 / (12 * nu) + 0.5 * (domain.bottom_wall_velocity + domain.top_wall_velocity)
    if isinstance(domain, PipeDomain):
        return f * domain.radius**2 / (8 * nu)
    if isinstance(domain, DuctDomain):
        return _duct_mean_coefficient() * f * (domain.width / 2) ** 2 / nu
    if isinstance(domain, BoxDomain):
        return 0.0
    raise TypeError(f"unknown domain {domain!r}")


def reynolds_length(domain) -> float:
    """Length in the Reynolds number: the pipe diameter, the channel gap or the duct side [m]."""
    if isinstance(domain, PipeDomain):
        return 2 * domain.radius
    if isinstance(domain, (ChannelDomain, DuctDomain)):
        return domain.width
    raise ValueError(f"a {domain.kind} domain has no Reynolds number (no walls)")


def reynolds_number(domain, fluid: FluidConfig, body_force) -> float:
    """Re = rho V_mean L / mu of the steady laminar flow (see the module docstring for L)."""
    return fluid.density * laminar_mean_velocity(domain, fluid, body_force) * reynolds_length(domain) / fluid.viscosity


def body_force_for_reynolds(domain, fluid: FluidConfig, reynolds: float) -> tuple[float, float, float]:
    """Body acceleration along x [m/s^2] whose steady laminar flow (walls at rest) has Reynolds number ``reynolds``."""
    unit = (1.0, 0.0, 0.0)
    if isinstance(domain, ChannelDomain) and (domain.bottom_wall_velocity or domain.top_wall_velocity):
        raise ValueError("body_force_for_reynolds: the channel's walls must be at rest")
    per_unit_force = reynolds_number(domain, fluid, unit)
    return (reynolds / per_unit_force, 0.0, 0.0)


def convective_time(domain, fluid: FluidConfig, body_force) -> float:
    """L / V_mean, the unit of t* = t V_mean / L, with L the length of the Reynolds number [s].

    ValueError where there is no mean flow (V_mean <= 0) or no such length (a box).
    """
    mean = laminar_mean_velocity(domain, fluid, body_force)
    if not mean > 0:
        raise ValueError(f"t* = t V_mean / L needs a mean flow velocity V_mean > 0 (got {mean!r})")
    return reynolds_length(domain) / mean
