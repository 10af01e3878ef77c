"""Verification of the solver against analytical laminar flows (paper section 3.1, Table 1).

``transient_poiseuille`` starts plane Poiseuille flow from rest with the paper's Table 1
parameters and measures, at chosen times, the RMS over all fluid markers of |v - v_exact|,
divided by the analytical maximum velocity at that time and by the steady maximum.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .config import CELL_MARGIN, KERNEL_SUPPORT_RATIO, ChannelDomain, FluidConfig, PipeDomain, SimulationConfig, TimeConfig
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
    table.attrs.update(markers=sim.marker_count, fluid_markers=sim.fluid_count, device=sim.device,
                       wall_time=dataset.attrs["wall_time"], steps=dataset.attrs["steps"],
                       rate=dataset.attrs["marker_evaluations_per_second"])
    return table
