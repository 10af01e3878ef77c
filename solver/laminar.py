"""Analytical laminar flows of the domains: steady profiles and start-up from rest.

These serve as initial conditions ("steady"), as the velocity scale of the speed of sound, and as
reference solutions written into each run's dataset. All take SI units; the flow runs along x,
driven by a body acceleration f [m/s^2] and, in a channel, by walls sliding along x.
"""

from __future__ import annotations

import numpy as np
from scipy import special

#: Terms of the Fourier and Fourier-Bessel series; enough for 1e-6 relative accuracy at t > 0.
SERIES_TERMS = 400


def channel_velocity(y, t, *, width, kinematic_viscosity, body_force, bottom_velocity=0.0, top_velocity=0.0):
    """x-velocity in a plane channel (walls at y = 0 and y = width) started from rest at t = 0.

    Steady part: Poiseuille f y (w - y) / (2 nu) plus Couette U_b + (U_t - U_b) y / w. The start-up
    transient is the sine series that cancels it at t = 0 (Morris, Fox & Zhu 1997, JCP 136, their
    series for the Poiseuille part). t = numpy.inf gives the steady profile.

    y: wall-normal coordinate [m]; t: time since start [s]; width: w [m];
    kinematic_viscosity: nu [m^2/s]; body_force: f [m/s^2]; bottom_velocity, top_velocity [m/s].
    """
    y = np.asarray(y, dtype=float)
    w, nu = width, kinematic_viscosity
    steady = body_force * y * (w - y) / (2 * nu) + bottom_velocity + (top_velocity - bottom_velocity) * y / w
    if np.isinf(t):
        return steady
    n = np.arange(1, SERIES_TERMS + 1)[:, None]
    odd = n % 2
    # Sine coefficients of -steady on (0, w): the Poiseuille, uniform and linear parts.
    coeff = (
        -4 * body_force * w**2 / (nu * np.pi**3 * n**3) * odd
        - 2 * bottom_velocity * (1 - (-1.0) ** n) / (n * np.pi)
        - 2 * (top_velocity - bottom_velocity) * (-1.0) ** (n + 1) / (n * np.pi)
    )
    decay = np.exp(-((n * np.pi / w) ** 2) * nu * t)
    return steady + np.sum(coeff * np.sin(n * np.pi * y.ravel()[None, :] / w) * decay, axis=0).reshape(y.shape)


def pipe_velocity(r, t, *, radius, kinematic_viscosity, body_force):
    """Axial velocity in a pipe of radius R started from rest at t = 0 (Hagen-Poiseuille at t = inf).

    u = f R^2 / (4 nu) [1 - (r/R)^2 - sum_n 8 J0(l_n r/R) / (l_n^3 J1(l_n)) exp(-l_n^2 nu t / R^2)],
    l_n the zeros of J0 (Szymanski 1932).

    r: distance from the axis [m]; t: time since start [s]; radius: R [m];
    kinematic_viscosity: nu [m^2/s]; body_force: f [m/s^2].
    """
    s = np.asarray(r, dtype=float) / radius
    scale = body_force * radius**2 / (4 * kinematic_viscosity)
    steady = 1 - s**2
    if np.isinf(t):
        return scale * steady
    lam = special.jn_zeros(0, SERIES_TERMS)[:, None]
    decay = np.exp(-(lam**2) * kinematic_viscosity * t / radius**2)
    terms = 8 * special.j0(lam * s.ravel()[None, :]) / (lam**3 * special.j1(lam)) * decay
    return scale * (steady - np.sum(terms, axis=0).reshape(s.shape))


def duct_velocity(y, z, *, width, kinematic_viscosity, body_force):
    """Steady axial velocity in a square duct [0, w] x [0, w] (the classical Fourier series).

    u = (16 f a^2 / (nu pi^3)) sum_{i odd} (-1)^((i-1)/2) [1 - cosh(i pi Z / 2a) / cosh(i pi / 2)]
        cos(i pi Y / 2a) / i^3, with a = w/2 and Y, Z measured from the duct's centre.
    """
    a = width / 2
    yy = np.asarray(y, dtype=float) - a
    zz = np.asarray(z, dtype=float) - a
    total = np.zeros(np.broadcast(yy, zz).shape)
    for i in range(1, 2 * 60, 2):
        k = i * np.pi / (2 * a)
        # cosh ratio written with exponentials so that large i does not overflow
        ratio = np.exp(k * (np.abs(zz) - a)) * (1 + np.exp(-2 * k * np.abs(zz))) / (1 + np.exp(-2 * k * a))
        total += (-1) ** ((i - 1) // 2) * (1 - ratio) * np.cos(k * yy) / i**3
    return 16 * body_force * a**2 / (kinematic_viscosity * np.pi**3) * total
