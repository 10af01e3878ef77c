"""Verification of the solver against analytical solutions: laminar flows (paper section 3.1, Table 1)
and the Stokes drag of a sphere (the BCE coupling of section 2.3).

``transient_poiseuille`` starts plane Poiseuille flow from rest with the paper's Table 1
parameters and measures, at chosen times, the RMS over all fluid markers of |v - v_exact|,
divided by the analytical maximum velocity at that time and by the steady maximum.

``stokes_drag`` holds a sphere of BCE markers in a fully periodic cube and drives the fluid past
it at a particle Reynolds number of 0.03: a simple cubic array of spheres, whose drag Hasimoto
(1959) and Sangani & Acrivos (1982) give in closed form. The drag measured gives the sphere's
hydrodynamic radius, the radius of the exact sphere that has that drag.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from scipy.optimize import brentq

from .config import (CELL_MARGIN, KERNEL_SUPPORT_RATIO, BodyConfig, BoxDomain, ChannelDomain, FluidConfig, PipeDomain,
                     SimulationConfig, TimeConfig)
from .geometry import velocity_at
from .simulation import Simulation

#: Paper Table 1: density [kg/m^3], viscosity [Pa s], body acceleration [m/s^2], channel width [m].
TABLE1 = {"density": 1000.0, "viscosity": 1.0e-3, "body_force": 5.0e-3, "width": 2.0e-3}

#: Sample times of the transient Poiseuille check [s]: nu t / w^2 from 0.025 to 0.5 (steady within 0.7%).
POISEUILLE_TIMES = (0.1, 0.2, 0.5, 1.0, 2.0)


def minimal_periodic_extent(spacing: float, smoothing_ratio: float) -> float:
    """Shortest periodic extent (a whole number of spacings) that holds 3 neighbour cells [m]."""
    cells = 3 * CELL_MARGIN * KERNEL_SUPPORT_RATIO * smoothing_ratio
    return math.ceil(cells - 1e-9) * spacing


def transient_poiseuille_config(markers_across: int = 20, end_time: float = POISEUILLE_TIMES[-1],
                                sample_interval: float = 0.1, smoothing_ratio: float = 1.4) -> SimulationConfig:
    """Plane Poiseuille start-up with the paper's Table 1 parameters, ``markers_across`` the gap."""
    dx = TABLE1["width"] / markers_across
    periodic = minimal_periodic_extent(dx, smoothing_ratio)
    return SimulationConfig(
        domain=ChannelDomain(width=TABLE1["width"], length=periodic, depth=periodic),
        fluid=FluidConfig(density=TABLE1["density"], viscosity=TABLE1["viscosity"]),
        spacing=dx,
        smoothing_ratio=smoothing_ratio,
        body_force=(TABLE1["body_force"], 0.0, 0.0),
        time=TimeConfig(end_time=end_time, sample_interval=sample_interval),
    )


def pipe_poiseuille_config(markers_across: int = 20, end_time: float = 1.0, smoothing_ratio: float = 1.4) -> SimulationConfig:
    """Pipe flow from rest, R = 1 mm, f = 1e-2 m/s^2 (u_max = 2.5 mm/s, Re = 2.5); steady within 1% at 1 s."""
    radius = 1.0e-3
    dx = 2 * radius / markers_across
    return SimulationConfig(
        domain=PipeDomain(radius=radius, length=minimal_periodic_extent(dx, smoothing_ratio)),
        fluid=FluidConfig(density=1000.0, viscosity=1.0e-3),
        spacing=dx,
        smoothing_ratio=smoothing_ratio,
        body_force=(1.0e-2, 0.0, 0.0),
        time=TimeConfig(end_time=end_time, sample_interval=end_time / 4),
    )


def velocity_errors(sim: Simulation) -> dict[str, float]:
    """RMS over fluid markers of |v - v_exact| over the exact maximum now and at steady state."""
    config = sim.config
    fluid = sim.fluid_state()
    exact = velocity_at(config, fluid["x"].astype(np.float64), sim.time)
    if exact is None:
        raise ValueError(f"no analytical solution for a {config.domain.kind} domain at t = {sim.time:g} s")
    err = fluid["v"].astype(np.float64)
    err[:, 0] -= exact
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    centre = np.zeros((1, 3))
    if isinstance(config.domain, ChannelDomain):
        centre[0, 1] = config.domain.width / 2
    now = abs(float(velocity_at(config, centre, sim.time)[0]))
    steady = abs(float(velocity_at(config, centre, np.inf)[0]))
    return {"rms_error": rms, "error_over_max_now": rms / now, "error_over_max_steady": rms / steady}


def error_table(config: SimulationConfig, times, device: str | None = None) -> pd.DataFrame:
    """Runs ``config`` and tabulates ``velocity_errors`` at each of ``times`` [s] (sample times of the run)."""
    sim = Simulation(config, device=device)
    wanted = sorted(times)
    rows = []

    def observe(s: Simulation) -> None:
        if any(abs(s.time - t) < 1e-9 * config.time.end_time for t in wanted):
            rows.append({"time": s.time, "step": s.step_count, **velocity_errors(s)})

    dataset = sim.run(observe)
    table = pd.DataFrame(rows)
    table.attrs.update(run_attributes(sim, dataset))
    return table


def run_attributes(sim: Simulation, dataset) -> dict:
    """What a verification table says of the run that made it: markers, fluid markers, device, stepping
    wall time [s], steps and marker-evaluations per second."""
    return dict(markers=sim.marker_count, fluid_markers=sim.fluid_count, device=sim.device,
                wall_time=dataset.attrs["wall_time"], steps=dataset.attrs["steps"],
                rate=dataset.attrs["marker_evaluations_per_second"])


#: Coefficients of the dilute series of Sangani & Acrivos 1982 (Int. J. Multiphase Flow 8, 343; the simple
#: cubic array), whose first term is Hasimoto's 1959 (J. Fluid Mech. 5, 317):
#: 1 / K = 1 - 1.7601 c^(1/3) + c - 1.5593 c^2 + 3.9799 c^(8/3) - 3.0734 c^(10/3), powers of c^(1/3).
ARRAY_DRAG_SERIES = ((1, -1.7601), (3, 1.0), (6, -1.5593), (8, 3.9799), (10, -3.0734))


def array_drag_factor(volume_fraction: float) -> float:
    """K of F = 6 pi mu a U K for a simple cubic array of spheres at ``volume_fraction`` c [1], U the
    mean velocity of the fluid relative to the spheres over the whole cell (spheres included): the
    dilute series ARRAY_DRAG_SERIES, for dilute arrays (the drag check's c is 0.0082)."""
    cube_root = volume_fraction ** (1.0 / 3.0)
    return 1.0 / (1.0 + sum(coefficient * cube_root**power for power, coefficient in ARRAY_DRAG_SERIES))


def array_drag(radius: float, cell: float, viscosity: float, velocity: float) -> float:
    """F = 6 pi mu a U K(c) [N]: the drag on each sphere of ``radius`` [m] in a simple cubic array of
    period ``cell`` [m], fluid of ``viscosity`` [Pa s] at mean velocity ``velocity`` [m/s] through it."""
    fraction = 4 / 3 * math.pi * radius**3 / cell**3
    return 6 * math.pi * viscosity * radius * velocity * array_drag_factor(fraction)


def hydrodynamic_radius(force: float, velocity: float, viscosity: float, cell: float) -> float:
    """The radius a_h [m] of the exact sphere whose array of period ``cell`` [m] feels ``force`` [N] at
    mean velocity ``velocity`` [m/s] in a fluid of ``viscosity`` [Pa s]: the root of
    ``array_drag(a_h, ...) = F``."""
    return brentq(lambda radius: array_drag(radius, cell, viscosity, velocity) - force, 1e-6 * cell, 0.45 * cell)


#: Particle Reynolds number rho U a / mu of the drag check: Stokes flow (Oseen's correction to an
#: isolated sphere's drag, 3/8 Re, is 1.1% here).
STOKES_REYNOLDS = 0.03
#: Side of the periodic cube over the sphere radius: volume fraction 0.0082, K = 1.53.
STOKES_CELL_RADII = 8
#: Length of the drag check in viscous times L^2 / nu, and the part of it the drag is averaged over
#: (the disturbance of the sphere fills the cube within about 0.04 L^2 / nu).
STOKES_END = 0.1
STOKES_AVERAGED = 0.5


def stokes_drag_config(markers_per_radius: int = 3, kernel: str = "cubic_spline") -> SimulationConfig:
    """A sphere of radius a = ``markers_per_radius`` dx held at the centre of a periodic cube of side
    STOKES_CELL_RADII a, water (rho = 1000 kg/m^3, mu = 1e-3 Pa s), dx = 0.1 mm, driven along x by the
    body force that gives a mean velocity U = STOKES_REYNOLDS mu / (rho a) past the exact sphere; run
    for STOKES_END viscous times, sampled ten times. The sound speed is 10 x 10 U."""
    dx, density, viscosity = 1.0e-4, 1000.0, 1.0e-3
    radius = markers_per_radius * dx
    cell = STOKES_CELL_RADII * radius
    velocity = STOKES_REYNOLDS * viscosity / (density * radius)
    force = array_drag(radius, cell, viscosity, velocity)
    end = STOKES_END * cell**2 * density / viscosity
    return SimulationConfig(
        domain=BoxDomain(size=(cell,) * 3), spacing=dx,
        fluid=FluidConfig(density=density, viscosity=viscosity, reference_velocity=10 * velocity, kernel=kernel),
        body_force=(force / (density * cell**3), 0.0, 0.0),
        time=TimeConfig(end_time=end, sample_interval=end / 10),
        bodies=(BodyConfig.sphere(radius, (cell / 2,) * 3, motion="fixed"),),
    )


def stokes_drag(config: SimulationConfig, device: str | None = None) -> pd.DataFrame:
    """Runs a ``stokes_drag_config`` from the fluid moving uniformly at the exact array's mean velocity
    and tabulates, for each sample interval, the mean force on the sphere [N] (the driving pressure
    gradient's share included), the mean velocity over the cell [m/s] (the mean of the interval's ends),
    their ratio over the exact sphere's 6 pi mu a K, and the hydrodynamic radius over a. The attrs hold
    the averages over the last STOKES_AVERAGED of the run ("drag_ratio", "radius_ratio") and how the
    two halves of that window differ ("radius_drift")."""
    sim = Simulation(config, device=device)
    fluid, sphere = config.fluid, config.bodies[0]
    radius, cell = sphere.radii[0], config.domain.size[0]
    exact = array_drag(radius, cell, fluid.viscosity, 1.0)  # per unit mean velocity [N s/m]
    start = config.body_force[0] * fluid.density * cell**3 / exact
    velocities = np.zeros((sim.fluid_count, 3))
    velocities[:, 0] = start * cell**3 / (sim.fluid_count * config.spacing**3)
    sim.set_fluid_velocities(velocities)
    ds = sim.run()
    force = ds.body_mean_force.values[1:, 0, 0]
    bulk = ds.bulk_velocity.values
    velocity = 0.5 * (bulk[1:] + bulk[:-1])
    table = pd.DataFrame({"time": ds.time.values[1:], "step": ds.step.values[1:], "force": force, "velocity": velocity})
    table["drag_ratio"] = table.force / (exact * table.velocity)
    table["radius_ratio"] = [hydrodynamic_radius(f, u, fluid.viscosity, cell) / radius for f, u in zip(force, velocity)]
    window = table[table.time > (1 - STOKES_AVERAGED) * config.time.end_time * (1 + 1e-9)]
    halves = np.array_split(window.radius_ratio.to_numpy(), 2)
    table.attrs.update(drag_ratio=float(window.drag_ratio.mean()), radius_ratio=float(window.radius_ratio.mean()),
                       radius_drift=float(halves[1].mean() - halves[0].mean()),
                       reynolds_number=float(fluid.density * velocity[-1] * radius / fluid.viscosity),
                       **run_attributes(sim, ds))
    return table
