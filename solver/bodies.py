"""BodySystem: the rigid bodies' device state and the launches that couple them to the fluid."""

from __future__ import annotations

import numpy as np
import warp as wp

from . import shapes
from .config import BodyConfig, BoxDomain, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig
from .geometry import MarkerSet, velocity_at
from .kernels import bodies as bk
from .kernels import boundaries as bd
from .kernels import lubrication as lk
from .kernels.sph import SPHParams
from .state import DeviceMarkers

MOTION_CODES = {"free": 0, "no_rotation": 1, "fixed": 2, "lateral_held": 3, "lateral_held_no_rotation": 4}
SHAPE_CODES = {"sphere": 0, "ellipsoid": 1, "cylinder": 2}

#: What a checkpoint keeps of the bodies: the state, the last stage's accelerations (the next step
#: places BCE markers with them), loads (samples report them) and the impulses since the last sample.
CHECKPOINT_STATE = ("position", "wraps", "velocity", "orientation", "omega", "accel", "alpha", "force", "torque",
                    "lub_force", "impulse", "angular_impulse")

#: Step used to differentiate the initial flow for the bodies' initial angular velocity [fraction of dx].
_VORTICITY_STEP = 0.5


def initial_motion(config: SimulationConfig, body: BodyConfig) -> tuple[np.ndarray, np.ndarray]:
    """Initial velocity [m/s] and world angular velocity [rad/s] of ``body``.

    Given values are used as they are; None takes the initial flow's velocity at the centre and
    half its vorticity there (so a body starts moving with the fluid). A fixed body starts at rest,
    a rotation-suppressed one without rotation, a laterally held one without lateral velocity.
    """
    centre = np.asarray(body.position, dtype=float)[None, :]

    def flow(points):
        if config.initial_velocity == "rest":
            return np.zeros(len(points))
        u = velocity_at(config, points, np.inf)
        return np.zeros(len(points)) if u is None else u

    velocity = np.zeros(3)
    velocity[0] = flow(centre)[0]
    if body.velocity is not None:
        velocity = np.asarray(body.velocity, dtype=float)
    step = _VORTICITY_STEP * config.spacing
    dudy = (flow(centre + [0, step, 0]) - flow(centre - [0, step, 0]))[0] / (2 * step)
    dudz = (flow(centre + [0, 0, step]) - flow(centre - [0, 0, step]))[0] / (2 * step)
    omega = 0.5 * np.array([0.0, dudz, -dudy])
    if body.angular_velocity is not None:
        omega = np.asarray(body.angular_velocity, dtype=float)
    if body.motion == "fixed":
        velocity, omega = np.zeros(3), np.zeros(3)
    if body.motion in ("no_rotation", "lateral_held_no_rotation"):
        omega = np.zeros(3)
    if body.motion.startswith("lateral_held"):
        velocity[1:] = 0.0
    if body.shape == "cylinder":
        velocity[2], omega[:2] = 0.0, 0.0
    return velocity, omega


def wall_geometry(config: SimulationConfig) -> bd.WallGeometry:
    """The domain's walls as the kernels see them."""
    d = config.domain
    g = bd.WallGeometry()
    g.kind = {ChannelDomain: 1, PipeDomain: 2, DuctDomain: 3, BoxDomain: 0}[type(d)]
    g.width = getattr(d, "width", 0.0)
    g.radius = getattr(d, "radius", 0.0)
    return g


def empty_body_geometry(device) -> bd.BodyGeometry:
    """A BodyGeometry for runs without bodies (the kernels never read it)."""
    g = bd.BodyGeometry()
    g.first_bce = 0
    g.bce_body = wp.zeros(1, dtype=wp.int32, device=device)
    g.position = wp.zeros(1, dtype=wp.vec3, device=device)
    g.orientation = wp.zeros(1, dtype=wp.quat, device=device)
    g.shape = wp.zeros(1, dtype=wp.int32, device=device)
    g.radii = wp.zeros(1, dtype=wp.vec3, device=device)
    return g


class BodySystem:
    """Device state of the bodies (SoA, one entry a body) and the kernels' launches.

    The state: centre X (wrapped into the periodic box, with the wraps counted), velocity V,
    orientation q, angular velocity omega' in the body frame; the start-of-step copies; the
    stage's loads; the impulse of the loads since the last sample (``impulse_time`` seconds of
    it), whose ratio is the interval's mean load. Markers are the DeviceMarkers the BCE markers
    live in.

    config: the config the replicas of a batch share (all but their bodies); bodies: every
    replica's bodies, replica after replica; body_replica: the replica of each; replicas: how many
    replicas the batch holds.
    """

    def __init__(self, config: SimulationConfig, markers: MarkerSet, walls: bd.WallGeometry, device,
                 bodies: list[BodyConfig], body_replica: np.ndarray, replicas: int):
        self.config = config
        self.device = device
        self.body_configs = list(bodies)
        self.count = len(self.body_configs)
        self.body_replica = np.asarray(body_replica)
        #: Whether Eq. 19 has pairs to sum: only where a body is not a sphere. Its pass visits every
        #: neighbour candidate of every BCE marker, so a run of spheres skips it.
        self.marker_lubrication = any(b.shape != "sphere" for b in self.body_configs)
        self.first_bce = markers.count - markers.bodies.count
        fluid_density = self.fluid_density = config.fluid.density
        body_force = np.asarray(config.body_force)
        depth = getattr(config.domain, "depth", None)

        rows = []
        for b in self.body_configs:
            length = depth if b.shape == "cylinder" else None
            vol = shapes.volume(b.shape, b.radii, length)
            mass = (b.density or fluid_density) * vol
            v, omega = initial_motion(config, b)
            omega_body = shapes.rotation_matrix(b.orientation).T @ omega
            rows.append(dict(volume=vol, mass=mass, inertia=shapes.principal_inertia(b.shape, b.radii, mass, length),
                             velocity=v, omega_body=omega_body))
        self.volumes = np.array([r["volume"] for r in rows])
        self.masses = np.array([r["mass"] for r in rows])
        self.initial_position = np.array([b.position for b in self.body_configs], dtype=float).reshape(-1, 3)
        self.extent = np.asarray(markers.extent)
        self.periodic = np.asarray(markers.periodic, dtype=bool)

        def arr(values, dtype):
            return wp.array(np.asarray(values, dtype=np.float32 if dtype is not wp.int32 else np.int32), dtype=dtype,
                            device=device)

        bm = markers.bodies
        self.bce_body = arr(bm.body, wp.int32)
        self.bce_offset = arr(bm.offsets, wp.vec3)
        self.bce_normal = arr(bm.normals, wp.vec3)
        self.bce_start = arr(bm.start, wp.int32)
        self.bce_force = wp.zeros(bm.count, dtype=wp.vec3, device=device)
        self.bce_moment = wp.zeros(bm.count, dtype=wp.vec3, device=device)

        self.replica = arr(self.body_replica, wp.int32)
        self.motion = arr([MOTION_CODES[b.motion] for b in self.body_configs], wp.int32)
        self.shape = arr([SHAPE_CODES[b.shape] for b in self.body_configs], wp.int32)
        self.planar = arr([int(b.shape == "cylinder") for b in self.body_configs], wp.int32)
        self.radii = arr([b.radii for b in self.body_configs], wp.vec3)
        self.mass = arr(self.masses, float)
        self.volume = arr(self.volumes, float)
        self.inertia = arr([r["inertia"] for r in rows], wp.vec3)
        # the driving body force stands for a pressure gradient -dp/dx = rho f, which pushes on the
        # displaced volume of every body: rho_fluid V_b f (reset every step where solver.driving holds the flow rate)
        self.drive_force = arr([fluid_density * vol * body_force for vol in self.volumes], wp.vec3)

        self.position = arr(self.initial_position, wp.vec3)
        self.wraps = wp.zeros(self.count, dtype=wp.vec3i, device=device)
        self.velocity = arr([r["velocity"] for r in rows], wp.vec3)
        self.orientation = wp.array(np.array([b.orientation for b in self.body_configs], dtype=np.float32),
                                    dtype=wp.quat, device=device)
        self.omega = arr([r["omega_body"] for r in rows], wp.vec3)
        self.accel = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.alpha = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.start_state = {name: wp.empty_like(getattr(self, name))
                            for name in ("position", "wraps", "velocity", "orientation", "omega")}
        self.force = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.torque = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.lub_force = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.impulse = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.angular_impulse = wp.zeros(self.count, dtype=wp.vec3, device=device)
        self.impulse_time = 0.0

        p = bk.BodyParams()
        p.origin = wp.vec3(*markers.origin)
        p.extent = wp.vec3(*markers.extent)
        p.periodic = wp.vec3i(*(int(v) for v in markers.periodic))
        self.params = p
        self.walls = walls
        self._flag = wp.zeros(replicas, dtype=float, device=device)
        g = bd.BodyGeometry()
        g.first_bce = self.first_bce
        g.bce_body = self.bce_body
        g.position = self.position
        g.orientation = self.orientation
        g.shape = self.shape
        g.radii = self.radii
        self.geometry = g

    # ------------------------------------------------------------------ stages
    def place_markers(self, m: DeviceMarkers, grid) -> None:
        """BCE markers' positions, velocities, normals and accelerations from the bodies' state."""
        wp.launch(bk.place_bce_markers, dim=m.count, device=self.device, inputs=[
            grid, m.kind, m.marker_id, self.first_bce, self.bce_body, self.bce_offset, self.bce_normal,
            self.position, self.velocity, self.orientation, self.omega, self.accel, self.alpha,
            m.x, m.v, m.surface_normal, m.boundary_omega, m.boundary_accel])

    def compute_loads(self, m: DeviceMarkers, grid, params: SPHParams) -> None:
        """Force and torque on every body: BCE pair forces, marker-wise and sphere lubrication."""
        cfg = self.config
        wp.launch(bk.bce_fluid_forces, dim=m.count, device=self.device, inputs=[
            grid, m.position_mass, m.replica, m.velocity_density, m.transport_pressure, m.kind, m.marker_id,
            m.surface_depth, m.boundary_omega, self.geometry, params, self.bce_force, self.bce_moment])
        if self.marker_lubrication:
            wp.launch(lk.marker_lubrication, dim=m.count, device=self.device, inputs=[
                grid, m.x, m.replica, m.v, m.kind, m.marker_id, self.first_bce, self.bce_body, self.shape,
                m.surface_depth, cfg.smoothing_length, cfg.kernel_support, cfg.lubrication_range, cfg.fluid.viscosity,
                self.bce_force])
        wp.launch(bk.sum_body_loads, dim=self.count, device=self.device, inputs=[
            self.bce_start, self.bce_force, self.bce_moment, self.bce_offset, self.orientation, self.omega,
            self.volume, cfg.fluid.viscosity, self.force, self.torque])
        wp.launch(lk.sphere_lubrication, dim=self.count, device=self.device, inputs=[
            grid, self.walls, self.replica, self.shape, self.radii, self.position, self.velocity, self.count,
            cfg.lubrication_range, cfg.fluid.viscosity, self.lub_force])

    def save_start(self) -> None:
        for name, copy in self.start_state.items():
            wp.copy(copy, getattr(self, name))

    def advance(self, time_step: wp.array, fraction: float, active: wp.array) -> None:
        """One stage of ``fraction`` of the time step time_step[0] [s] from the step's start, for
        the bodies of the replicas ``active`` marks."""
        s = self.start_state
        wp.launch(bk.advance_bodies, dim=self.count, device=self.device, inputs=[
            self.params, self.replica, active, self.motion, self.planar, self.mass, self.inertia, self.drive_force,
            self.force, self.torque, self.lub_force,
            s["position"], s["wraps"], s["velocity"], s["orientation"], s["omega"], time_step, fraction,
            self.position, self.wraps, self.velocity, self.orientation, self.omega, self.accel, self.alpha])

    def advance_multistep(self, time_step: wp.array, weights: wp.array, history: dict, active: wp.array) -> None:
        """One Adams-Bashforth step of time_step[0] [s] with ``weights`` for the bodies of the replicas
        ``active`` marks, the impulses included; ``history`` holds the loads and rates of the two
        steps before (names as ``multistep_history``), which move one step back."""
        h = history
        wp.launch(bk.advance_bodies_multistep, dim=self.count, device=self.device, inputs=[
            self.params, self.replica, active, self.motion, self.planar, self.mass, self.inertia, self.drive_force,
            self.force, self.torque, self.lub_force, time_step, weights,
            h["load_1"], h["load_2"], h["torque_1"], h["torque_2"], h["dw_1"], h["dw_2"], h["dq_1"], h["dq_2"],
            self.position, self.wraps, self.velocity, self.orientation, self.omega, self.accel, self.alpha,
            self.impulse, self.angular_impulse])

    def multistep_history(self) -> dict:
        """Zeroed arrays for the two steps before: load and torque (world frame), angular
        acceleration (body frame) and quaternion rate, by name."""
        return {f"{name}_{level}": wp.zeros(self.count, dtype=dtype, device=self.device)
                for name, dtype in (("load", wp.vec3), ("torque", wp.vec3), ("dw", wp.vec3), ("dq", wp.quat))
                for level in (1, 2)}

    def accumulate_impulse(self, time_step: wp.array) -> None:
        """Adds the step of time_step[0] [s] just taken to the impulses since the last sample (the
        caller adds it to ``impulse_time``)."""
        wp.launch(bk.accumulate_impulse, dim=self.count, device=self.device, inputs=[
            self.force, self.lub_force, self.drive_force, self.torque, time_step, self.impulse, self.angular_impulse])

    def reset_impulse(self) -> None:
        """Starts the next sample interval's impulses from zero."""
        self.impulse.zero_()
        self.angular_impulse.zero_()
        self.impulse_time = 0.0

    # ------------------------------------------------------------------ checks and samples
    def through_walls(self, m: DeviceMarkers) -> np.ndarray:
        """Per replica, True if the surface of any of its bodies has crossed a wall."""
        self._flag.zero_()
        wp.launch(lk.bodies_through_walls, dim=m.count, device=self.device,
                  inputs=[self.walls, m.kind, m.replica, m.x, m.surface_normal, m.surface_depth, self._flag])
        return self._flag.numpy() > 0

    def sample(self) -> dict[str, np.ndarray]:
        """Host copies of the bodies' state and loads, in world frame, x unwrapped [SI].

        "force" and "torque" are the last stage's loads; "mean_force" and "mean_torque" their mean
        over the time since the last ``reset_impulse`` (impulse over time; the last loads before
        any step is taken). The force on a held sphere at 3 markers a radius fluctuates by more
        than twice its lift (the H100 lift profiles): the mean keeps every step's share of an
        interval, where a sample keeps one instant of it.
        """
        force = (self.force.numpy() + self.lub_force.numpy() + self.drive_force.numpy()).astype(np.float64)
        torque = self.torque.numpy().astype(np.float64)
        if self.impulse_time > 0.0:
            mean_force = self.impulse.numpy().astype(np.float64) / self.impulse_time
            mean_torque = self.angular_impulse.numpy().astype(np.float64) / self.impulse_time
        else:
            mean_force, mean_torque = force, torque
        x = self.position.numpy().astype(np.float64) + self.wraps.numpy() * np.where(self.periodic, self.extent, 0.0)
        q = self.orientation.numpy().astype(np.float64)
        omega = np.array([shapes.rotation_matrix(qk) @ wk for qk, wk in zip(q, self.omega.numpy())]).reshape(-1, 3)
        return {
            "position": x,
            "travel": x[:, 0] - self.initial_position[:, 0],
            "quaternion": q,
            "velocity": self.velocity.numpy().astype(np.float64),
            "angular_velocity": omega,
            "force": force,
            "torque": torque,
            "mean_force": mean_force,
            "mean_torque": mean_torque,
        }

    def overlapping_spheres(self, bodies: range) -> tuple[int, int] | None:
        """A pair among ``bodies`` (indices) of spheres whose surfaces intersect (minimum image), or None."""
        x = self.position.numpy().astype(np.float64)
        for i in bodies:
            bi = self.body_configs[i]
            for j in range(i + 1, bodies.stop):
                bj = self.body_configs[j]
                if bi.shape != "sphere" or bj.shape != "sphere":
                    continue
                d = x[j] - x[i]
                d = np.where(self.periodic, d - self.extent * np.round(d / self.extent), d)
                if np.linalg.norm(d) < bi.radii[0] + bj.radii[0]:
                    return i, j
        return None
