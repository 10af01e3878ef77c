"""Simulation: sets a run up on a device, advances it, checks its health and samples it."""

from __future__ import annotations

import math
import os
import platform
import time as wallclock
from dataclasses import dataclass
from typing import Callable

import numpy as np
import warp as wp
import xarray as xr

from . import checkpoint as ckpt
from . import dimensionless
from .config import CELL_MARGIN, BoxDomain, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig, continuation_key
from .geometry import FLUID, build_markers, stack_replicas
from .bodies import CHECKPOINT_STATE, BodySystem, wall_geometry
from .driving import CHECKPOINT_STATE as DRIVING_STATE
from .driving import Driving, bulk_velocity
from .integrator import EVALUATIONS_PER_STEP, SCHEMES, VISCOUS_STABILITY
from .kernels import spacing, sph
from .neighbours import DEFAULT_REACH, CellList
from .observe import PAIRED_SPACING, Recorder, lateral_position
from .state import CHECKPOINT_FIELDS, DeviceMarkers


#: beta_max of the no-slip extrapolation (Morris, Fox & Zhu 1997 use 1.5).
MAX_SLIP_FACTOR = 4.0


class SimulationDiverged(RuntimeError):
    """A run stopped because its state went wrong; carries the time [s], step and cause.

    samples: where BatchedSimulation.run returns it, the replica's observables up to its last
    sample before the failure (an xarray.Dataset, attributes as a finished run's plus
    ``diverged_time`` [s], ``diverged_step`` and ``diverged_cause``), to see what led to it; else None.
    """

    def __init__(self, time: float, step: int, cause: str):
        super().__init__(f"simulation diverged at t = {time:.6g} s (step {step}): {cause}")
        self.time = time
        self.step = step
        self.cause = cause
        self.samples = None


class StoppedAtDeadline(RuntimeError):
    """BatchedSimulation.run reached its ``stop_at`` wall-clock time and stopped, its checkpoint
    written at that step: loading the checkpoint goes on from there. Carries the time [s] and step."""

    def __init__(self, time: float, step: int):
        super().__init__(f"stopped at its deadline at t = {time:.6g} s (step {step}), checkpoint written")
        self.time = time
        self.step = step


@dataclass(frozen=True)
class StepLimits:
    """Stability limits of the time step for the current state [s] (paper section 2.5)."""

    acoustic: float
    viscous: float
    force: float

    @property
    def stable(self) -> float:
        return min(self.acoustic, self.viscous, self.force)

    @property
    def binding(self) -> str:
        """The name of the limit that sets ``stable``: "acoustic", "viscous" or "force"."""
        return min((self.acoustic, "acoustic"), (self.viscous, "viscous"), (self.force, "force"))[1]


def step_limits(config: SimulationConfig, max_speed: float, max_accel: float) -> StepLimits:
    """Acoustic C h / (c_s + |v|max), viscous C h^2 / nu and force C sqrt(h / |a|max) limits; the
    viscous one scaled by the integrator's stability on the real axis (solver.integrator)."""
    t, h = config.time, config.smoothing_length
    return StepLimits(
        acoustic=t.courant * h / (config.sound_speed + max_speed),
        viscous=VISCOUS_STABILITY[t.integrator] * t.viscous_number * h * h / config.fluid.kinematic_viscosity,
        force=t.force_number * math.sqrt(h / max_accel) if max_accel > 0 else math.inf,
    )


def sph_params(config: SimulationConfig) -> sph.SPHParams:
    """The kernels' constants for ``config``; kernel_norm makes 4 pi int W r^2 dr = 1 for its
    FluidConfig.kernel."""
    f, h = config.fluid, config.smoothing_length
    p = sph.SPHParams()
    p.h = h
    p.inv_h = 1.0 / h
    p.support = config.kernel_support
    wendland = f.kernel == "wendland_c2"
    p.wendland = int(wendland)
    p.kernel_norm = 21.0 / (16.0 * math.pi * h**3) if wendland else 1.0 / (4.0 * math.pi * h**3)
    p.rho0 = f.density
    p.eos_scale = config.sound_speed**2 * f.density / f.eos_exponent
    p.gamma = f.eos_exponent
    p.background_pressure = f.background_pressure
    p.viscosity = f.viscosity
    p.eps_h2 = f.viscous_regularisation * h * h
    p.xsph = f.xsph
    p.max_slip_factor = MAX_SLIP_FACTOR
    p.density_diffusion = f.density_diffusion * h * config.sound_speed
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
             "body_force_x": config.body_force[0], "hold_flow_rate": int(config.hold_flow_rate),
             "spacing": config.spacing,
             "smoothing_length": config.smoothing_length, "sound_speed": config.sound_speed}
    if isinstance(d, PipeDomain):
        attrs.update(radius=d.radius, length=d.length)
    elif isinstance(d, ChannelDomain):
        attrs.update(width=d.width, length=d.length, depth=d.depth)
    elif isinstance(d, DuctDomain):
        attrs.update(width=d.width, length=d.length)
    if not isinstance(d, BoxDomain):
        attrs.update(mean_velocity=dimensionless.laminar_mean_velocity(d, f, config.body_force),
                     reynolds_number=dimensionless.reynolds_number(d, f, config.body_force))
    return attrs


def sample_times(config: SimulationConfig) -> list[float]:
    """The run's sample times [s]: every ``sample_interval`` from 0, and the end time if it falls between."""
    t_cfg = config.time
    n_samples = int(math.floor(t_cfg.end_time / t_cfg.sample_interval + 1e-9))
    times = [k * t_cfg.sample_interval for k in range(n_samples + 1)]
    if t_cfg.end_time - times[-1] > 1e-9 * t_cfg.end_time:
        times.append(t_cfg.end_time)
    return times


def continues(earlier: SimulationConfig, later: SimulationConfig) -> str | None:
    """Why a run of ``later`` cannot go on from a state of ``earlier`` as if it had run from the
    start, or None if it can: the two must differ only in their end time, the later one's no earlier,
    and the earlier one's sample times must be the first of the later one's (so its end time lies
    on the sample grid, or is the later one's too)."""
    if continuation_key(earlier) != continuation_key(later):
        return "they differ in more than their end time"
    if later.time.end_time < earlier.time.end_time:
        return f"it ends at {later.time.end_time:g} s, before {earlier.time.end_time:g} s"
    before, after = sample_times(earlier), sample_times(later)
    if not np.allclose(before, after[:len(before)], rtol=0.0, atol=1e-9 * later.time.end_time):
        return (f"the earlier end time {earlier.time.end_time:g} s is not one of its sample times "
                f"(every {later.time.sample_interval:g} s)")
    return None


def batch_key(config: SimulationConfig) -> str:
    """Runs whose configs have equal keys may advance together in one BatchedSimulation: they agree
    in everything but their bodies and their seed."""
    return config.replace(bodies=(), seed=0).to_json(sort_keys=True)


class BatchedSimulation:
    """Independent runs ("replicas") of configs that share a ``batch_key``, advanced together on one device.

    The replicas' markers live in one set of arrays, each tagged with its replica, and one set of
    kernel launches advances them all; the neighbour grid gives every replica cells of its own,
    so no marker ever sees another replica's (solver.kernels.neighbours). All replicas take the
    same time step, the smallest their stability limits allow. A replica whose health check fails
    is frozen and reported; the others go on. ``run()`` returns, for each config in order, its
    dataset or the SimulationDiverged that ended it. neighbour_reach: neighbour cells per search
    radius (a speed setting; results agree to round-off). capture_steps: replay each step from a
    captured CUDA graph (solver.integrator: it takes the host's launch overhead out of small runs,
    1.85x at 3e4 markers on an H200; off by default, solver.integrator says why).
    """

    def __init__(self, configs, device: str | None = None, *, neighbour_reach: int = DEFAULT_REACH,
                 capture_steps: bool = False):
        configs = list(configs)
        if not configs:
            raise ValueError("BatchedSimulation: needs at least one config")
        key = batch_key(configs[0])
        for k, c in enumerate(configs[1:], start=1):
            if batch_key(c) != key:
                raise ValueError(f"BatchedSimulation: config {k} differs from config 0 in more than its bodies and "
                                 f"seed (batch_key); such runs cannot share a batch")
        self.configs = configs
        self.config = configs[0].replace(bodies=())
        self.device = resolve_device(device)
        sets = [build_markers(c) for c in configs]
        markers, self.layout = stack_replicas(sets)
        self.replica_marker_counts = [s.count for s in sets]
        self.replica_fluid_counts = [int(np.sum(s.kinds == FLUID)) for s in sets]
        integrator = SCHEMES[self.config.time.integrator]
        self.markers = DeviceMarkers.from_markers(markers, self.config.fluid.density, self.device,
                                                  replica=self.layout.replica,
                                                  start_state=integrator.needs_start_state)
        self.cells = CellList(markers.origin, markers.extent, markers.periodic,
                              CELL_MARGIN * self.config.kernel_support, markers.count, self.device,
                              reach=neighbour_reach, replicas=len(configs))
        walls = wall_geometry(self.config)
        bodies = [b for c in configs for b in c.bodies]
        body_replica = np.repeat(np.arange(len(configs), dtype=np.int32), [len(c.bodies) for c in configs])
        self.bodies = BodySystem(self.config, markers, walls, self.device, bodies, body_replica, len(configs)) \
            if bodies else None
        self.active = wp.ones(len(configs), dtype=wp.int32, device=self.device)
        self.failures: list[SimulationDiverged | None] = [None] * len(configs)
        self.driving = Driving(self.config, len(configs), self.device)
        self.integrator = integrator(self.markers, self.cells, sph_params(self.config), walls, self.device,
                                     self.active, self.driving, self.bodies, capture=capture_steps,
                                     conserve_volume=self.config.fluid.conserve_volume)
        if self.bodies:
            self.bodies.place_markers(self.markers, self.cells.grid)
        self._stats = wp.zeros((len(configs), 5), dtype=float, device=self.device)
        self.recorders = [Recorder(c) for c in configs]
        self.samples_taken = 0
        self.time = 0.0
        self.step_count = 0
        self.stepping_time = 0.0  # of every session so far: a checkpoint's, with this one's once run() returns [s]
        self.restarts = 0
        self.continued_from: float | None = None  # time [s] of the shorter runs' state it went on from (extend)
        self.limits = step_limits(self.config, 0.0, float(np.linalg.norm(self.config.body_force)))
        self.dt = self.config.time.fixed_time_step or self.limits.stable

    @property
    def marker_count(self) -> int:
        return self.markers.count

    @property
    def replica_count(self) -> int:
        return len(self.configs)

    def running(self) -> list[int]:
        """The replicas that have not failed."""
        return [r for r, f in enumerate(self.failures) if f is None]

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

    def _fail(self, replica: int, cause: str) -> None:
        """Records replica's failure and freezes it (a lone Simulation raises instead)."""
        self.failures[replica] = SimulationDiverged(self.time, self.step_count, cause)
        active = self.active.numpy()
        active[replica] = 0
        self.active.assign(active)

    def check_health(self) -> None:
        """Fails every replica whose state is broken; then sets the adaptive time step from the rest."""
        m, h = self.markers, self.config.health
        self._stats.zero_()
        wp.launch(sph.fluid_health, dim=m.count,
                  inputs=[m.kind, m.replica, m.x, m.v, m.dv_dt, m.rho, self.cells.grid, self.config.fluid.density,
                          self._stats],
                  device=self.device)
        stats = self._stats.numpy().astype(np.float64)
        bodies_through = self.bodies.through_walls(m) if self.bodies else None
        body_state = self.bodies.sample() if self.bodies else None
        limits = {}
        for r in self.running():
            cause = self._replica_fault(r, stats[r], bodies_through, body_state)
            if cause:
                self._fail(r, cause)
                continue
            limits[r] = step_limits(self.config, stats[r, 0], stats[r, 1])
        if not limits:
            return
        self.limits = min(limits.values(), key=lambda lim: lim.stable)
        for r, lim in limits.items():
            if self.dt > h.max_time_step_ratio * lim.stable:
                self._fail(r, f"CFL violated: time step {self.dt:.3g} s exceeds the stable limit {lim.stable:.3g} s "
                              f"(acoustic {lim.acoustic:.3g}, viscous {lim.viscous:.3g}, force {lim.force:.3g}) "
                              f"by more than {h.max_time_step_ratio:g}x")
        if self.config.time.fixed_time_step is None:
            self.dt = self.limits.stable

    def _pairing_note(self, r: int) -> str:
        """How far replica r's fluid had paired at its last sample (observe.pairing), for a cause."""
        rows = self.recorders[r].rows
        if not rows or not np.isfinite(rows[-1]["paired_fraction"]):
            return ""
        last = rows[-1]
        return (f"; at the last sample (t = {last['time']:.6g} s) {100 * last['paired_fraction']:.1f}% of the fluid "
                f"markers had a fluid neighbour nearer than {PAIRED_SPACING:g} dx and the nearest two were "
                f"{last['nearest_fluid_spacing']:.3f} dx apart (README, \"Marker pairing\")")

    def _replica_fault(self, r: int, stats: np.ndarray, bodies_through, body_state) -> str | None:
        """What is wrong with replica r, or None."""
        h = self.config.health
        max_speed, _, max_dev, non_finite, escaped = stats
        if self.bodies:
            own = self.layout.bodies[r]
            if bodies_through[r]:
                return "a body crossed a wall (its surface lies beyond the wall)"
            bad = [k for k in own if not all(np.all(np.isfinite(v[k])) for v in body_state.values())]
            if bad:
                return f"body {bad[0] - own.start} has a non-finite state (NaN or inf)"
            pair = self.bodies.overlapping_spheres(own)
            if pair:
                return f"bodies {pair[0] - own.start} and {pair[1] - own.start} overlap"
        if non_finite:
            return "non-finite position, velocity, acceleration or density (NaN or inf)" + self._pairing_note(r)
        if escaped:
            return "a fluid marker left the domain through a wall"
        if max_dev > h.max_density_deviation:
            return f"max |rho/rho0 - 1| = {max_dev:.3g} exceeds the bound {h.max_density_deviation:g}"
        mach = max_speed / self.config.sound_speed
        if mach > h.max_mach:
            return (f"Mach number |v|max / c_s = {mach:.3g} exceeds the bound {h.max_mach:g} "
                    f"(|v|max = {max_speed:.3g} m/s, c_s = {self.config.sound_speed:.3g} m/s)")
        return None

    # ---------------------------------------------------------------- running
    def _sample_times(self) -> list[float]:
        return sample_times(self.config)

    def _nearest_fluid_spacing(self) -> wp.array:
        """Each marker's distance to its nearest fluid marker [m] (kernels.spacing), in the markers'
        sorted order, in scratch; the kernel support where none is nearer.

        The markers are binned first, so that the grid holds them at the first sample and after a
        restart too; the next step's sort of the same positions then leaves them as they are, so
        the run goes on as it would have. The pressure, which a step rewrites before reading and so
        does not sort, follows the markers here: the sample and a snapshot report it.
        """
        m = self.markers
        self.integrator.sort(also=[m.pressure])
        nearest = m.scratch[wp.float32]
        wp.launch(spacing.nearest_fluid_spacing, dim=m.count,
                  inputs=[self.cells.grid, m.position_mass, m.replica, m.kind, self.config.kernel_support, nearest],
                  device=self.device)
        return nearest

    def _sample(self) -> None:
        state = self.markers.to_numpy(also={"nearest_spacing": self._nearest_fluid_spacing()})
        bodies = None
        if self.bodies:
            bodies = self.bodies.sample()
            self.bodies.reset_impulse()
        self.samples_taken += 1
        drive = self.driving.acceleration()
        for r in self.running():
            own = self.layout.bodies[r]
            mine = {k: v[self.layout.markers[r]] for k, v in state.items()}
            own_bodies = {k: v[own.start:own.stop] for k, v in bodies.items()} if len(own) else None
            self.recorders[r].sample(time=self.time, step=self.step_count, time_step=self.dt, state=mine,
                                     bodies=own_bodies, bulk_velocity=self._bulk_velocity(mine, own, own_bodies),
                                     drive_acceleration=float(drive[r]))

    def _bulk_velocity(self, state: dict[str, np.ndarray], own: range, bodies: dict | None) -> float:
        """One replica's flow rate over the cross-section [m/s] (solver.driving.bulk_velocity)."""
        fluid = state["kind"] == FLUID
        displaced, body_vx = np.zeros(0), np.zeros(0)
        if bodies is not None:
            displaced = self.config.fluid.density * self.bodies.volumes[own.start:own.stop]
            body_vx = bodies["velocity"][:, 0]
        return bulk_velocity(state["mass"][fluid], state["v"][fluid, 0], displaced, body_vx)

    def run(self, observer: Callable[["BatchedSimulation"], None] | None = None, *,
            checkpoint: str | os.PathLike | None = None, checkpoint_interval: float = 600.0,
            stop_at: float | None = None) -> list:
        """Advances every replica to the end time, sampling every ``sample_interval``.

        Returns, per config, its dataset or the SimulationDiverged that stopped it (with its
        samples up to then as ``samples``). observer:
        called with the simulation at every sample time (after the sample is taken). checkpoint:
        a file to write the whole state to (``save_checkpoint``) at the first health check after
        every ``checkpoint_interval`` seconds of wall time; ``load_checkpoint`` resumes from it.
        A run resumed from a checkpoint counts the steps and stepping time of every session.
        stop_at: a wall-clock time (``time.time()``, s since the epoch), for a job with a time
        limit: at the first health check after it the checkpoint is written and StoppedAtDeadline
        raised, so that nothing since the last checkpoint is lost; it needs ``checkpoint``.
        """
        if stop_at is not None and checkpoint is None:
            raise ValueError("run(stop_at=...) needs a checkpoint to write when it stops")
        end = self.config.time.end_time
        resumed = self.stepping_time
        start = last_save = wallclock.perf_counter()
        control = self.config.time.control_interval
        for target in self._sample_times()[self.samples_taken:]:
            while target - self.time > 1e-9 * end and self.running():
                self.step(min(self.dt, target - self.time))
                if checkpoint is None or self.step_count % control != 0:
                    continue
                stopping = stop_at is not None and wallclock.time() >= stop_at
                if stopping or wallclock.perf_counter() - last_save >= checkpoint_interval:
                    wp.synchronize_device(self.device)
                    self.save_checkpoint(checkpoint, wall_time=resumed + wallclock.perf_counter() - start)
                    last_save = wallclock.perf_counter()
                if stopping:
                    raise StoppedAtDeadline(self.time, self.step_count)
            if not self.running():
                break
            self.time = max(self.time, target)
            self._sample()
            if observer is not None:
                observer(self)
        wp.synchronize_device(self.device)
        wall = self.stepping_time = resumed + wallclock.perf_counter() - start
        evaluations = EVALUATIONS_PER_STEP[self.config.time.integrator]
        rate = self.marker_count * evaluations * self.step_count / wall if wall > 0 else 0.0
        results = []
        for r, config in enumerate(self.configs):
            attrs = domain_attributes(config)
            attrs.update(
                config_json=config.to_json(),
                device=self.device,
                device_name=wp.get_device(self.device).name,
                host=platform.node(),
                fluid_markers=self.replica_fluid_counts[r],
                boundary_markers=self.replica_marker_counts[r] - self.replica_fluid_counts[r],
                steps=self.step_count,
                wall_time=wall,
                restarts=self.restarts,
                batch_size=self.replica_count,
                batch_markers=self.marker_count,
                marker_evaluations_per_second=rate,
                warp_version=wp.__version__,
            )
            failure = self.failures[r]
            if failure is None:
                results.append(self.recorders[r].dataset(attrs))
                continue
            attrs.update(steps=failure.step, diverged_time=failure.time, diverged_step=failure.step,
                         diverged_cause=failure.cause)
            failure.samples = self.recorders[r].dataset(attrs)
            results.append(failure)
        return results

    # ---------------------------------------------------------------- checkpoints
    def save_checkpoint(self, path: str | os.PathLike, *, wall_time: float | None = None) -> None:
        """Writes the whole state of the batch to ``path`` (solver.checkpoint). wall_time: stepping
        time so far [s] (default: every session's up to the end of the last ``run()``, so a finished
        batch's state taken further later counts the time it took to get there)."""
        arrays = ckpt.prefixed("markers", ckpt.host_arrays(self.markers, CHECKPOINT_FIELDS))
        if self.bodies:
            arrays.update(ckpt.prefixed("bodies", ckpt.host_arrays(self.bodies, CHECKPOINT_STATE)))
        if self.driving.hold:
            arrays.update(ckpt.prefixed("driving", ckpt.host_arrays(self.driving, DRIVING_STATE)))
        arrays.update(ckpt.prefixed("integrator", self.integrator.checkpoint_arrays()))
        for r, recorder in enumerate(self.recorders):
            arrays.update(ckpt.prefixed(_samples_prefix(r), recorder.to_arrays()))
        meta = dict(
            configs=[c.to_json(sort_keys=True) for c in self.configs], markers=self.marker_count,
            time=self.time, step=self.step_count, dt=self.dt, samples_taken=self.samples_taken,
            limits=[self.limits.acoustic, self.limits.viscous, self.limits.force],
            failures=[None if f is None else [f.time, f.step, f.cause] for f in self.failures],
            wall_time=self.stepping_time if wall_time is None else wall_time, restarts=self.restarts,
            impulse_time=self.bodies.impulse_time if self.bodies else 0.0,
            integrator=self.integrator.checkpoint_meta(), continued_from=self.continued_from,
        )
        ckpt.write(path, meta, arrays)

    def load_checkpoint(self, path: str | os.PathLike, *, extend: bool = False) -> None:
        """Restores the state ``save_checkpoint`` wrote to ``path``; ``run()`` then goes on from there.

        extend: the file may also be a state of these runs with an earlier end time (``continues``),
        such as the one saved when they finished: ``run()`` then takes them on to their own end time,
        their samples so far kept, as if they had been run to it at once; ``continued_from`` [s]
        records where they went on from (kept through later checkpoints).
        Raises CheckpointMismatch, leaving this simulation as it was, if the file was written for
        other configs (in another order) or another marker layout.
        """
        meta, arrays = ckpt.read(path)
        extending = meta["configs"] != [c.to_json(sort_keys=True) for c in self.configs]
        if extending and not (extend and len(meta["configs"]) == self.replica_count):
            raise ckpt.CheckpointMismatch(f"checkpoint {path} was written for other runs than these "
                                          f"{self.replica_count}; delete it to start them afresh")
        if extending:
            reasons = [continues(SimulationConfig.from_json(text), c) for text, c in zip(meta["configs"], self.configs)]
            why = next((f"run {k}: {r}" for k, r in enumerate(reasons) if r), None)
            if why:
                raise ckpt.CheckpointMismatch(f"checkpoint {path} cannot take these runs further ({why})")
        markers = ckpt.unprefixed("markers", arrays)
        if meta["markers"] != self.marker_count or len(markers["x"]) != self.marker_count:
            raise ckpt.CheckpointMismatch(f"checkpoint {path} holds {meta['markers']} markers, these runs have "
                                          f"{self.marker_count} (another solver version?); delete it to start afresh")
        bodies = ckpt.unprefixed("bodies", arrays)
        missing = [name for name in CHECKPOINT_STATE if name not in bodies] if self.bodies else []
        if missing or (self.bodies and "impulse_time" not in meta):
            raise ckpt.CheckpointMismatch(f"checkpoint {path} lacks the bodies' {', '.join(missing) or 'impulse_time'} "
                                          f"(written by an older solver); delete it to start afresh")
        driving = ckpt.unprefixed("driving", arrays)
        if self.driving.hold and any(name not in driving for name in DRIVING_STATE):
            raise ckpt.CheckpointMismatch(f"checkpoint {path} lacks the state of the flow-rate control; "
                                          f"delete it to start afresh")
        integrator = ckpt.unprefixed("integrator", arrays)
        if any(name not in integrator for name in self.integrator.history):
            raise ckpt.CheckpointMismatch(f"checkpoint {path} lacks the {self.integrator.scheme} integrator's "
                                          f"rate history; delete it to start afresh")
        ckpt.assign_arrays(self.markers, CHECKPOINT_FIELDS, markers)
        self.integrator.restore(integrator, meta.get("integrator", {}))
        if self.driving.hold:
            self.driving.restore(driving)
        if self.bodies:
            ckpt.assign_arrays(self.bodies, CHECKPOINT_STATE, bodies)
            self.bodies.impulse_time = meta["impulse_time"]
        for r, recorder in enumerate(self.recorders):
            recorder.restore(ckpt.unprefixed(_samples_prefix(r), arrays))
        self.time, self.step_count, self.dt = meta["time"], meta["step"], meta["dt"]
        self.samples_taken = meta["samples_taken"]
        self.limits = StepLimits(*meta["limits"])
        self.failures = [None if f is None else SimulationDiverged(*f) for f in meta["failures"]]
        self.active.assign(np.array([f is None for f in self.failures], dtype=np.int32))
        self.stepping_time = meta["wall_time"]
        self.restarts = meta["restarts"] + 1
        self.continued_from = meta["time"] if extending else meta.get("continued_from")


def _samples_prefix(replica: int) -> str:
    """Namespace of a replica's samples in a checkpoint."""
    return f"samples{replica}"


@dataclass(frozen=True)
class ReplicaProgress:
    """How far one run of a checkpointed batch had come.

    config: the run's config; failure: its SimulationDiverged, or None; times: its sample times [s];
    lateral: its bodies' r/R or y/w per sample, shape (samples, bodies), or None (no bodies, or a box);
    flow_rate: its bulk velocity over the laminar mean velocity V per sample, or None (a box, or a
    checkpoint written before the bulk velocity was sampled).
    """

    config: SimulationConfig
    failure: SimulationDiverged | None
    times: np.ndarray
    lateral: np.ndarray | None
    flow_rate: np.ndarray | None = None


def checkpoint_progress(path: str | os.PathLike) -> list[ReplicaProgress]:
    """Each run's progress in the checkpoint at ``path``, read without the marker arrays (for
    watching a long batch while it runs)."""
    meta, arrays = ckpt.read(path, only="samples")
    progress = []
    for r, (text, failure) in enumerate(zip(meta["configs"], meta["failures"])):
        config = SimulationConfig.from_json(text)
        samples = ckpt.unprefixed(_samples_prefix(r), arrays)
        positions = samples.get("bodies.position")
        lateral = None if positions is None or positions.size == 0 else lateral_position(config, positions)
        flow_rate = None
        if "bulk_velocity" in samples and not isinstance(config.domain, BoxDomain):
            flow_rate = samples["bulk_velocity"] / dimensionless.laminar_mean_velocity(config.domain, config.fluid,
                                                                                      config.body_force)
        progress.append(ReplicaProgress(config, None if failure is None else SimulationDiverged(*failure),
                                        samples["time"], lateral, flow_rate))
    return progress


def checkpoint_datasets(path: str | os.PathLike) -> list:
    """Each run of the checkpointed batch at ``path`` as the dataset ``run()`` returns, holding its
    samples so far (or the SimulationDiverged that stopped it): a batch can be looked at, collected
    and reported while it runs. Attributes as a finished run's where the checkpoint knows them,
    plus ``in_progress`` = 1, ``checkpoint_time`` [s] (how far the batch had come) and ``end_time``
    [s]; the device attributes only a running simulation knows are left out."""
    meta, arrays = ckpt.read(path, only=("samples", "markers.kind", "markers.replica"))
    fluid, replica = arrays["markers.kind"] == FLUID, arrays["markers.replica"]
    datasets = []
    for r, (text, failure) in enumerate(zip(meta["configs"], meta["failures"])):
        if failure is not None:
            datasets.append(SimulationDiverged(*failure))
            continue
        config = SimulationConfig.from_json(text)
        recorder = Recorder(config)
        recorder.restore(ckpt.unprefixed(_samples_prefix(r), arrays))
        attrs = domain_attributes(config)
        attrs.update(config_json=config.to_json(), fluid_markers=int(np.sum(fluid & (replica == r))),
                     boundary_markers=int(np.sum(~fluid & (replica == r))), steps=meta["step"], wall_time=meta["wall_time"],
                     restarts=meta["restarts"], batch_size=len(meta["configs"]), in_progress=1,
                     checkpoint_time=meta["time"], end_time=config.time.end_time)
        datasets.append(recorder.dataset(attrs))
    return datasets


class Simulation(BatchedSimulation):
    """A run of ``config`` on ``device`` ("cpu", "cuda:N", or None for the first GPU if any).

    ``run()`` advances to ``config.time.end_time`` and returns the sampled observables; a broken
    state raises SimulationDiverged (from ``step`` at the health check that found it). The same
    config on the CPU gives the same result every time. neighbour_reach, capture_steps: as for
    BatchedSimulation.
    """

    def __init__(self, config: SimulationConfig, device: str | None = None, *, neighbour_reach: int = DEFAULT_REACH,
                 capture_steps: bool = False):
        super().__init__([config], device, neighbour_reach=neighbour_reach, capture_steps=capture_steps)
        self.config = config
        self.fluid_count = self.replica_fluid_counts[0]
        self.boundary_count = self.marker_count - self.fluid_count

    def _fail(self, replica: int, cause: str) -> None:
        raise SimulationDiverged(self.time, self.step_count, cause)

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

    def run(self, observer: Callable[["Simulation"], None] | None = None, **checkpointing) -> xr.Dataset:
        """Advances to the end time, sampling every ``sample_interval``; returns the observables.

        observer: called with the simulation at every sample time (after the sample is taken);
        checkpointing: ``checkpoint`` and ``checkpoint_interval`` as for BatchedSimulation.run.
        """
        return super().run(observer, **checkpointing)[0]
