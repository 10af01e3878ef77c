"""Simulation: sets a run up on a device, advances it, checks its health and samples it."""

from __future__ import annotations

import math
import platform
import time as wallclock
from dataclasses import dataclass
from typing import Callable

import numpy as np
import warp as wp
import xarray as xr

from . import dimensionless
from .config import CELL_MARGIN, BoxDomain, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig
from .geometry import FLUID, build_markers
from .bodies import BodySystem, wall_geometry
from .integrator import EVALUATIONS_PER_STEP, Integrator
from .kernels import sph
from .neighbours import DEFAULT_REACH, CellList
from .observe import Recorder
from .state import DeviceMarkers


#: beta_max of the no-slip extrapolation (Morris, Fox & Zhu 1997 use 1.5).
MAX_SLIP_FACTOR = 4.0


class SimulationDiverged(RuntimeError):
    """A run stopped because its state went wrong; carries the time [s], step and cause."""

    def __init__(self, time: float, step: int, cause: str):
        super().__init__(f"simulation diverged at t = {time:.6g} s (step {step}): {cause}")
        self.time = time
        self.step = step
        self.cause = cause


@dataclass(frozen=True)
class StepLimits:
    """Stability limits of the time step for the current state [s] (paper section 2.5)."""

    acoustic: float
    viscous: float
    force: float

    @property
    def stable(self) -> float:
        return min(self.acoustic, self.viscous, self.force)


def step_limits(config: SimulationConfig, max_speed: float, max_accel: float) -> StepLimits:
    """Acoustic C h / (c_s + |v|max), viscous C h^2 / nu and force C sqrt(h / |a|max) limits."""
    t, h = config.time, config.smoothing_length
    return StepLimits(
        acoustic=t.courant * h / (config.sound_speed + max_speed),
        viscous=t.viscous_number * h * h / config.fluid.kinematic_viscosity,
        force=t.force_number * math.sqrt(h / max_accel) if max_accel > 0 else math.inf,
    )


def sph_params(config: SimulationConfig) -> sph.SPHParams:
    """The kernels' constants for ``config``."""
    f, h = config.fluid, config.smoothing_length
    p = sph.SPHParams()
    p.h = h
    p.support = config.kernel_support
    p.kernel_norm = 1.0 / (4.0 * math.pi * h**3)
    p.rho0 = f.density
    p.eos_scale = config.sound_speed**2 * f.density / f.eos_exponent
    p.gamma = f.eos_exponent
    p.background_pressure = f.background_pressure
    p.viscosity = f.viscosity
    p.eps_h2 = f.viscous_regularisation * h * h
    p.xsph = f.xsph
    p.body_force = wp.vec3(*config.body_force)
    p.max_slip_factor = MAX_SLIP_FACTOR
    return p


def resolve_device(device: str | None) -> str:
    """``device`` itself, or "cuda:0" when None and a GPU is present, else "cpu"."""
    wp.init()
    if device is None:
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    return str(wp.get_device(device))


def domain_attributes(config: SimulationConfig) -> dict:
    """Physical parameters of the run that analysis needs, as dataset attributes (SI units)."""
    d, f = config.domain, config.fluid
    attrs = {"domain_kind": d.kind, "density": f.density, "viscosity": f.viscosity,
             "body_force_x": config.body_force[0], "spacing": config.spacing,
             "smoothing_length": config.smoothing_length, "sound_speed": config.sound_speed}
    if isinstance(d, PipeDomain):
        attrs.update(radius=d.radius, length=d.length)
    elif isinstance(d, (ChannelDomain, DuctDomain)):
        attrs.update(width=d.width, length=d.length)
    if not isinstance(d, BoxDomain):
        attrs.update(mean_velocity=dimensionless.laminar_mean_velocity(d, f, config.body_force),
                     reynolds_number=dimensionless.reynolds_number(d, f, config.body_force))
    return attrs


class Simulation:
    """A run of ``config`` on ``device`` ("cpu", "cuda:N", or None for the first GPU if any).

    ``run()`` advances to ``config.time.end_time`` and returns the sampled observables. The same
    config on the CPU gives the same result every time. neighbour_reach: neighbour cells per
    kernel support (a speed setting; results agree to round-off).
    """

    def __init__(self, config: SimulationConfig, device: str | None = None, *, neighbour_reach: int = DEFAULT_REACH):
        self.config = config
        self.device = resolve_device(device)
        markers = build_markers(config)
        self.fluid_count = int(np.sum(markers.kinds == FLUID))
        self.boundary_count = markers.count - self.fluid_count
        self.markers = DeviceMarkers.from_markers(markers, config.fluid.density, self.device)
        self.cells = CellList(markers.origin, markers.extent, markers.periodic,
                              CELL_MARGIN * config.kernel_support, markers.count, self.device, reach=neighbour_reach)
        walls = wall_geometry(config)
        self.bodies = BodySystem(config, markers, walls, self.device) if config.bodies else None
        self.integrator = Integrator(self.markers, self.cells, sph_params(config), walls, self.device, self.bodies)
        if self.bodies:
            self.bodies.place_markers(self.markers, self.cells.grid)
        self._stats = wp.zeros(5, dtype=float, device=self.device)
        self.time = 0.0
        self.step_count = 0
        self.limits = step_limits(config, 0.0, float(np.linalg.norm(config.body_force)))
        self.dt = config.time.fixed_time_step or self.limits.stable

    @property
    def marker_count(self) -> int:
        return self.markers.count

    def state(self) -> dict[str, np.ndarray]:
        """Host copies of every marker array, in the initial marker order."""
        return self.markers.to_numpy()

    def fluid_state(self) -> dict[str, np.ndarray]:
        """Positions "x" [m], velocities "v" [m/s], densities "rho" and pressures "pressure" of the fluid."""
        s = self.state()
        fluid = s["kind"] == FLUID
        return {k: s[k][fluid] for k in ("x", "v", "rho", "pressure")}

    def set_fluid_velocities(self, velocities: np.ndarray) -> None:
        """Replaces the fluid velocities [m/s], given in the initial order of the fluid markers.

        For initial conditions that ``config.initial_velocity`` does not offer.
        """
        velocities = np.asarray(velocities, dtype=np.float32)
        if velocities.shape != (self.fluid_count, 3):
            raise ValueError(f"velocities: expected shape ({self.fluid_count}, 3), got {velocities.shape}")
        ids = self.markers.marker_id.numpy()
        v = self.markers.v.numpy()
        fluid = ids < self.fluid_count  # build_markers lists the fluid first
        v[fluid] = velocities[ids[fluid]]
        self.markers.v.assign(v)

    # ---------------------------------------------------------------- stepping
    def step(self, dt: float | None = None) -> None:
        """Advances one time step of ``dt`` [s] (default: the current time step)."""
        dt = self.dt if dt is None else dt
        interval = self.config.time.density_reinit_interval
        reinit = self.step_count > 0 and self.step_count % interval == 0
        self.integrator.step(dt, reinit)
        self.time += dt
        self.step_count += 1
        if self.step_count % self.config.time.control_interval == 0:
            self.check_health()

    def check_health(self) -> None:
        """Raises SimulationDiverged if the state is broken; else updates the adaptive time step."""
        m, h = self.markers, self.config.health
        self._stats.zero_()
        wp.launch(sph.fluid_health, dim=m.count,
                  inputs=[m.kind, m.x, m.v, m.dv_dt, m.rho, self.cells.grid, self.config.fluid.density, self._stats],
                  device=self.device)
        max_speed, max_accel, max_dev, non_finite, escaped = (float(s) for s in self._stats.numpy())

        def diverged(cause: str):
            raise SimulationDiverged(self.time, self.step_count, cause)

        if self.bodies:
            self._check_bodies(diverged)
        if non_finite:
            diverged("non-finite position, velocity, acceleration or density (NaN or inf)")
        if escaped:
            diverged("a fluid marker left the domain through a wall")
        if max_dev > h.max_density_deviation:
            diverged(f"max |rho/rho0 - 1| = {max_dev:.3g} exceeds the bound {h.max_density_deviation:g}")
        mach = max_speed / self.config.sound_speed
        if mach > h.max_mach:
            diverged(f"Mach number |v|max / c_s = {mach:.3g} exceeds the bound {h.max_mach:g} "
                     f"(|v|max = {max_speed:.3g} m/s, c_s = {self.config.sound_speed:.3g} m/s)")
        self.limits = step_limits(self.config, max_speed, max_accel)
        if self.dt > h.max_time_step_ratio * self.limits.stable:
            lim = self.limits
            diverged(f"CFL violated: time step {self.dt:.3g} s exceeds the stable limit {lim.stable:.3g} s "
                     f"(acoustic {lim.acoustic:.3g}, viscous {lim.viscous:.3g}, force {lim.force:.3g}) "
                     f"by more than {h.max_time_step_ratio:g}x")
        if self.config.time.fixed_time_step is None:
            self.dt = self.limits.stable

    def _check_bodies(self, diverged) -> None:
        b = self.bodies
        state = b.sample()
        if b.through_walls(self.markers):
            diverged("a body crossed a wall (its surface lies beyond the wall)")
        bad = [k for k in range(b.count) if not all(np.all(np.isfinite(v[k])) for v in state.values())]
        if bad:
            diverged(f"body {bad[0]} has a non-finite state (NaN or inf)")
        pair = b.overlapping_spheres()
        if pair:
            diverged(f"bodies {pair[0]} and {pair[1]} overlap")

    # ---------------------------------------------------------------- running
    def run(self, observer: Callable[["Simulation"], None] | None = None) -> xr.Dataset:
        """Advances to the end time, sampling every ``sample_interval``; returns the observables.

        observer: called with the simulation at every sample time (after the sample is taken).
        """
        t_cfg = self.config.time
        recorder = Recorder(self.config)
        n_samples = int(math.floor(t_cfg.end_time / t_cfg.sample_interval + 1e-9))
        sample_times = [k * t_cfg.sample_interval for k in range(n_samples + 1)]
        if t_cfg.end_time - sample_times[-1] > 1e-9 * t_cfg.end_time:
            sample_times.append(t_cfg.end_time)
        start = wallclock.perf_counter()
        start_step = self.step_count
        for target in sample_times:
            while target - self.time > 1e-9 * t_cfg.end_time:
                self.step(min(self.dt, target - self.time))
            self.time = max(self.time, target)
            recorder.sample(time=self.time, step=self.step_count, time_step=self.dt, state=self.state(),
                            bodies=self.bodies.sample() if self.bodies else None)
            if observer is not None:
                observer(self)
        wp.synchronize_device(self.device)
        wall = wallclock.perf_counter() - start
        steps = self.step_count - start_step
        attrs = domain_attributes(self.config)
        attrs.update(
            config_json=self.config.to_json(),
            device=self.device,
            device_name=wp.get_device(self.device).name,
            host=platform.node(),
            fluid_markers=self.fluid_count,
            boundary_markers=self.boundary_count,
            steps=steps,
            wall_time=wall,
            marker_evaluations_per_second=self.marker_count * EVALUATIONS_PER_STEP * steps / wall if wall > 0 else 0.0,
            warp_version=wp.__version__,
        )
        return recorder.dataset(attrs)


def batch_key(config: SimulationConfig) -> str:
    """Runs whose configs have equal keys may advance together in one BatchedSimulation: they agree
    in everything but their bodies and their seed."""
    return config.replace(bodies=(), seed=0).to_json(sort_keys=True)


class BatchedSimulation:
    """Independent runs ("replicas") of configs that share a ``batch_key``, advanced together on one device.

    ``run()`` returns, for each config in order, its dataset or the SimulationDiverged that ended it:
    one replica's failure never stops the others.
    """

    def __init__(self, configs, device: str | None = None):
        configs = list(configs)
        if not configs:
            raise ValueError("BatchedSimulation: needs at least one config")
        key = batch_key(configs[0])
        for k, c in enumerate(configs[1:], start=1):
            if batch_key(c) != key:
                raise ValueError(f"BatchedSimulation: config {k} differs from config 0 in more than its bodies and "
                                 f"seed (batch_key); such runs cannot share a batch")
        self.configs = configs
        self.device = resolve_device(device)
        self._runs = [Simulation(c, device=self.device) for c in configs]
        self.replica_marker_counts = [s.marker_count for s in self._runs]
        self.marker_count = sum(self.replica_marker_counts)

    def run(self) -> list:
        results = []
        for sim in self._runs:
            try:
                results.append(sim.run())
            except SimulationDiverged as exc:
                results.append(exc)
        return results
