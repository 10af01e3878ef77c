"""Initial marker sets: the fluid fill and the wall BCE layers of each domain.

Fluid markers sit on a lattice of spacing dx whose cells tile the fluid region exactly, so the
wall surface lies half a spacing beyond the outermost fluid layer:

- channel and duct: a Cartesian lattice at (i + 1/2) dx; the walls are further layers of the same
  lattice, ``wall_layers`` deep, carrying the wall velocity;
- pipe: concentric rings at r = (k + 1/2) dx with round(2 pi r / dx) markers each, in slices
  dx apart along the axis; the wall continues the rings beyond r = R;
- box: a Cartesian lattice filling the periodic box.

Bodies: their BCE markers are the sites (i + 1/2) dx of the Cartesian lattice (the fluid's own
lattice in a channel, duct or box) that fall in a shell one kernel support deep below the body's
surface at its initial pose; they keep those body-frame offsets for the rest of the run. Fluid
markers inside a body, or nearer than half a spacing to one of its BCE markers, are removed. A
cylinder's markers fill every z-slice of the channel's periodic depth.

Every marker's mass is rho_0 times the volume of its lattice cell, so the density starts at rho_0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scipy.spatial import cKDTree

from . import laminar, shapes
from .config import BoxDomain, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig

FLUID = 0
WALL = 1
BODY = 2


@dataclass(frozen=True)
class BodyMarkers:
    """BCE markers of all bodies, body after body.

    body: (M,) index of each marker's body; offsets, normals: (M, 3) position relative to the
    centre and outward unit surface normal, body frame [m]; depths: (M,) distance behind the
    surface [m]; start: (n_bodies + 1,) first marker of each body.
    """

    body: np.ndarray
    offsets: np.ndarray
    normals: np.ndarray
    depths: np.ndarray
    start: np.ndarray

    @property
    def count(self) -> int:
        return len(self.body)


@dataclass(frozen=True)
class MarkerSet:
    """Markers of one run, before they go to the device.

    positions, velocities: (N, 3) [m], [m/s]; masses: (N,) [kg]; kinds: (N,) FLUID or WALL;
    normals: unit normal of the nearest wall surface, pointing into the fluid (zero for fluid);
    depths: distance of a wall marker behind that surface [m] (zero for fluid);
    origin, extent: the axis-aligned box holding every marker [m]; periodic: per axis;
    bodies: the BCE markers' body-frame data (the last ``bodies.count`` markers, in that order).
    Markers are listed fluid first, then walls, then bodies.
    """

    positions: np.ndarray
    velocities: np.ndarray
    masses: np.ndarray
    kinds: np.ndarray
    normals: np.ndarray
    depths: np.ndarray
    origin: np.ndarray
    extent: np.ndarray
    periodic: tuple[bool, bool, bool]
    bodies: BodyMarkers

    @property
    def count(self) -> int:
        return len(self.masses)


def _cartesian(counts_lo, counts_hi, dx) -> np.ndarray:
    """Lattice points (i + 1/2) dx for integer i in [lo, hi) per axis, as an (N, 3) array."""
    axes = [(np.arange(lo, hi) + 0.5) * dx for lo, hi in zip(counts_lo, counts_hi)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def _rings(k_lo: int, k_hi: int, dx: float, slices: int) -> tuple[np.ndarray, np.ndarray]:
    """Ring lattice of rings k_lo..k_hi-1 (r = (k + 1/2) dx), repeated in ``slices`` along x.

    Returns positions (N, 3) and the cross-section area of each marker's cell (N,).
    """
    ys, zs, areas = [], [], []
    for k in range(k_lo, k_hi):
        r = (k + 0.5) * dx
        n = max(1, round(2 * np.pi * r / dx))
        theta = (np.arange(n) + 0.5 * (k % 2)) * 2 * np.pi / n
        ys.append(r * np.cos(theta))
        zs.append(r * np.sin(theta))
        areas.append(np.full(n, 2 * np.pi * r * dx / n))
    y, z, area = (np.concatenate(a) for a in (ys, zs, areas))
    x = (np.arange(slices) + 0.5) * dx
    positions = np.stack(
        [np.repeat(x, len(y)), np.tile(y, slices), np.tile(z, slices)], axis=1
    )
    return positions, np.tile(area, slices)


def build_markers(config: SimulationConfig) -> MarkerSet:
    """Fluid and wall markers of ``config``'s domain, with initial velocities."""
    d, dx, layers = config.domain, config.spacing, config.wall_layers
    rho0 = config.fluid.density
    cell_volume = dx**3

    if isinstance(d, ChannelDomain):
        nx, ny, nz = (round(v / dx) for v in (d.length, d.width, d.depth))
        fluid = _cartesian((0, 0, 0), (nx, ny, nz), dx)
        bottom = _cartesian((0, -layers, 0), (nx, 0, nz), dx)
        top = _cartesian((0, ny, 0), (nx, ny + layers, nz), dx)
        walls = np.concatenate([bottom, top])
        wall_u = np.concatenate([np.full(len(bottom), d.bottom_wall_velocity), np.full(len(top), d.top_wall_velocity)])
        fluid_volume = np.full(len(fluid), cell_volume)
        wall_volume = np.full(len(walls), cell_volume)
        origin = np.array([0.0, -layers * dx, 0.0])
        extent = np.array([d.length, d.width + 2 * layers * dx, d.depth])
    elif isinstance(d, PipeDomain):
        nr, nx = round(d.radius / dx), round(d.length / dx)
        fluid, fluid_area = _rings(0, nr, dx, nx)
        walls, wall_area = _rings(nr, nr + layers, dx, nx)
        wall_u = np.zeros(len(walls))
        fluid_volume, wall_volume = fluid_area * dx, wall_area * dx
        outer = d.radius + layers * dx
        origin = np.array([0.0, -outer, -outer])
        extent = np.array([d.length, 2 * outer, 2 * outer])
    elif isinstance(d, DuctDomain):
        nx, n = round(d.length / dx), round(d.width / dx)
        every = _cartesian((0, -layers, -layers), (nx, n + layers, n + layers), dx)
        inside = np.all((every[:, 1:] > 0) & (every[:, 1:] < d.width), axis=1)
        fluid, walls = every[inside], every[~inside]
        wall_u = np.zeros(len(walls))
        fluid_volume = np.full(len(fluid), cell_volume)
        wall_volume = np.full(len(walls), cell_volume)
        origin = np.array([0.0, -layers * dx, -layers * dx])
        extent = np.array([d.length, d.width + 2 * layers * dx, d.width + 2 * layers * dx])
    elif isinstance(d, BoxDomain):
        fluid = _cartesian((0, 0, 0), tuple(round(s / dx) for s in d.size), dx)
        walls = np.zeros((0, 3))
        wall_u = np.zeros(0)
        fluid_volume = np.full(len(fluid), cell_volume)
        wall_volume = np.zeros(0)
        origin = np.zeros(3)
        extent = np.array(d.size, dtype=float)
    else:
        raise TypeError(f"unknown domain {d!r}")

    if config.jitter > 0:
        rng = np.random.default_rng(config.seed)
        fluid = fluid + rng.uniform(-config.jitter, config.jitter, size=fluid.shape) * dx

    periodic_lengths = np.where(d.periodic, extent, 0.0)
    bce = body_markers(config)
    keep = _outside_bodies(config, fluid, bce, periodic_lengths)
    fluid, fluid_volume = fluid[keep], fluid_volume[keep]
    bce_positions = _bce_world_positions(config, bce, origin, periodic_lengths)

    fluid_velocity = np.zeros_like(fluid)
    if config.initial_velocity == "steady":
        fluid_velocity[:, 0] = steady_velocity(config, fluid)
    wall_velocity = np.zeros_like(walls)
    wall_velocity[:, 0] = wall_u
    normals, depths = wall_surface(config, walls)
    bce_normals = np.concatenate([shapes.rotation_matrix(b.orientation) @ bce.normals[bce.start[k]:bce.start[k + 1]].T
                                  for k, b in enumerate(config.bodies)], axis=1).T if bce.count else np.zeros((0, 3))

    return MarkerSet(
        positions=np.concatenate([fluid, walls, bce_positions]),
        velocities=np.concatenate([fluid_velocity, wall_velocity, np.zeros((bce.count, 3))]),
        masses=rho0 * np.concatenate([fluid_volume, wall_volume, np.full(bce.count, cell_volume)]),
        kinds=np.concatenate([np.full(len(fluid), FLUID), np.full(len(walls), WALL),
                              np.full(bce.count, BODY)]).astype(np.int32),
        normals=np.concatenate([np.zeros_like(fluid), normals, bce_normals]),
        depths=np.concatenate([np.zeros(len(fluid)), depths, bce.depths]),
        origin=origin,
        extent=extent,
        periodic=d.periodic,
        bodies=bce,
    )


def body_markers(config: SimulationConfig) -> BodyMarkers:
    """BCE markers of every body: the lattice sites (i + 1/2) dx in a shell one kernel support deep
    below the surface, at the body's initial pose (see the module docstring)."""
    dx, depth = config.spacing, config.kernel_support
    parts, start = [], [0]
    for k, b in enumerate(config.bodies):
        centre = np.asarray(b.position)
        reach = shapes.bounding_radius(b.shape, b.radii) + dx
        axes = [(np.arange(np.floor((c - reach) / dx - 0.5), np.ceil((c + reach) / dx) + 1) + 0.5) * dx for c in centre]
        if b.shape == "cylinder":
            axes[2] = (np.arange(round(config.domain.depth / dx)) + 0.5) * dx
        grid = np.meshgrid(*axes, indexing="ij")
        sites = np.stack([g.ravel() for g in grid], axis=1)
        local = (sites - centre) @ shapes.rotation_matrix(b.orientation)  # A^T (x - X), row-wise
        sd, normal = shapes.signed_distance(b.shape, b.radii, local)
        shell = (sd < 0) & (sd > -depth)
        parts.append((np.full(int(shell.sum()), k), local[shell], normal[shell], -sd[shell]))
        start.append(start[-1] + int(shell.sum()))
    if not parts:
        empty = np.zeros((0, 3))
        return BodyMarkers(np.zeros(0, dtype=np.int32), empty, empty, np.zeros(0), np.zeros(1, dtype=np.int32))
    body, offsets, normals, depths = (np.concatenate(p) for p in zip(*parts))
    return BodyMarkers(body.astype(np.int32), offsets, normals, depths, np.asarray(start, dtype=np.int32))


def _min_image(d: np.ndarray, periodic_lengths: np.ndarray) -> np.ndarray:
    """Separations under the minimum image along axes of nonzero periodic length."""
    lengths = np.where(periodic_lengths > 0, periodic_lengths, 1.0)
    return np.where(periodic_lengths > 0, d - lengths * np.round(d / lengths), d)


def _outside_bodies(config: SimulationConfig, fluid: np.ndarray, bce: BodyMarkers, periodic_lengths) -> np.ndarray:
    """Mask of fluid markers outside every body and at least half a spacing from its BCE markers."""
    keep = np.ones(len(fluid), dtype=bool)
    if not config.bodies:
        return keep
    tree = cKDTree(fluid)
    for k, b in enumerate(config.bodies):
        rotation = shapes.rotation_matrix(b.orientation)
        reach = shapes.bounding_radius(b.shape, b.radii) + config.spacing
        idx = _fluid_near(tree, fluid, np.asarray(b.position), reach, periodic_lengths, b.shape == "cylinder")
        rel = _min_image(fluid[idx] - np.asarray(b.position), periodic_lengths)
        if b.shape == "cylinder":
            rel[:, 2] = 0.0
        sd, _ = shapes.signed_distance(b.shape, b.radii, rel @ rotation)
        world_offsets = bce.offsets[bce.start[k]:bce.start[k + 1]] @ rotation.T
        if b.shape == "cylinder":
            world_offsets = world_offsets.copy()
            world_offsets[:, 2] = 0.0
        close, _ = cKDTree(world_offsets).query(rel, distance_upper_bound=0.5 * config.spacing)
        keep[idx[(sd < 0) | np.isfinite(close)]] = False
    return keep


def _fluid_near(tree: cKDTree, fluid: np.ndarray, centre: np.ndarray, reach: float, periodic_lengths,
                spans_depth: bool) -> np.ndarray:
    """Indices of fluid markers within ``reach`` of ``centre`` or of its periodic images (a cylinder:
    within reach of its axis, over the whole depth)."""
    if spans_depth:
        rel = _min_image(fluid - centre, periodic_lengths)
        return np.nonzero(np.hypot(rel[:, 0], rel[:, 1]) < reach)[0]
    shifts = [np.array([0.0, 0.0, 0.0])]
    for axis, length in enumerate(periodic_lengths):
        if length > 0:
            shifts = [s + d * np.eye(3)[axis] * length for s in shifts for d in (-1.0, 0.0, 1.0)]
    found = set()
    for shift in shifts:
        found.update(tree.query_ball_point(centre + shift, reach))
    return np.array(sorted(found), dtype=int)


def _bce_world_positions(config: SimulationConfig, bce: BodyMarkers, origin, periodic_lengths) -> np.ndarray:
    """Initial world positions of the BCE markers, wrapped into the periodic box [m]."""
    out = np.zeros((bce.count, 3))
    for k, b in enumerate(config.bodies):
        sl = slice(bce.start[k], bce.start[k + 1])
        out[sl] = np.asarray(b.position) + bce.offsets[sl] @ shapes.rotation_matrix(b.orientation).T
    lengths = np.where(periodic_lengths > 0, periodic_lengths, 1.0)
    wrapped = origin + np.mod(out - origin, lengths)
    return np.where(periodic_lengths > 0, wrapped, out)


def wall_surface(config: SimulationConfig, walls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal into the fluid and depth behind the wall surface of each wall marker.

    Channel and duct walls are planes (a duct's corner markers face the corner edge); the pipe
    wall is the cylinder r = R.
    """
    d = config.domain
    normals = np.zeros_like(walls)
    if isinstance(d, PipeDomain):
        r = np.hypot(walls[:, 1], walls[:, 2])
        normals[:, 1], normals[:, 2] = -walls[:, 1] / r, -walls[:, 2] / r
        return normals, r - d.radius
    if isinstance(d, (ChannelDomain, DuctDomain)):
        axes = (1,) if isinstance(d, ChannelDomain) else (1, 2)
        outside = np.zeros_like(walls)
        for k in axes:
            below, above = walls[:, k] < 0, walls[:, k] > d.width
            outside[below, k] = walls[below, k]
            outside[above, k] = walls[above, k] - d.width
        depth = np.linalg.norm(outside, axis=1)
        return -outside / depth[:, None], depth
    return normals, np.zeros(len(walls))


def velocity_at(config: SimulationConfig, positions: np.ndarray, t: float) -> np.ndarray | None:
    """Analytical x-velocity at ``positions`` and time t since start from rest [m/s].

    None where the domain has no analytical solution at that time (the duct is known only at
    steady state; the box has none). t = numpy.inf gives the steady profile.
    """
    d, nu, f = config.domain, config.fluid.kinematic_viscosity, config.body_force[0]
    if isinstance(d, ChannelDomain):
        return laminar.channel_velocity(
            positions[:, 1], t, width=d.width, kinematic_viscosity=nu, body_force=f,
            bottom_velocity=d.bottom_wall_velocity, top_velocity=d.top_wall_velocity,
        )
    if isinstance(d, PipeDomain):
        r = np.hypot(positions[:, 1], positions[:, 2])
        return laminar.pipe_velocity(r, t, radius=d.radius, kinematic_viscosity=nu, body_force=f)
    if isinstance(d, DuctDomain) and np.isinf(t):
        return laminar.duct_velocity(positions[:, 1], positions[:, 2], width=d.width, kinematic_viscosity=nu, body_force=f)
    return None


def steady_velocity(config: SimulationConfig, positions: np.ndarray) -> np.ndarray:
    """Steady laminar x-velocity at ``positions`` (zero in a box) [m/s]."""
    u = velocity_at(config, positions, np.inf)
    return np.zeros(len(positions)) if u is None else u


@dataclass(frozen=True)
class ReplicaLayout:
    """Where each replica's markers and bodies sit in a stacked MarkerSet.

    replica: (N,) replica of each marker; markers: per replica, the indices of its markers in
    the stacked set, in its own MarkerSet's order; bodies: per replica, its range of body indices.
    """

    replica: np.ndarray
    markers: list[np.ndarray]
    bodies: list[range]


def stack_replicas(sets: list[MarkerSet]) -> tuple[MarkerSet, ReplicaLayout]:
    """One MarkerSet holding independent replicas of the same domain (a batch).

    The replicas' fluid and wall markers come first, replica after replica, then every replica's
    BCE markers, so that the stacked set keeps MarkerSet's rule that BCE markers come last; body
    indices are renumbered across replicas. The replicas share the box; the neighbour search keeps
    them apart by the ``replica`` tag.
    """
    first = sets[0]
    own = [s.count - s.bodies.count for s in sets]
    own_start = np.concatenate([[0], np.cumsum(own)])
    bce_start = own_start[-1] + np.concatenate([[0], np.cumsum([s.bodies.count for s in sets])])
    body_start = np.concatenate([[0], np.cumsum([len(s.bodies.start) - 1 for s in sets])])

    def stacked(name: str) -> np.ndarray:
        arrays = [getattr(s, name) for s in sets]
        return np.concatenate([a[:n] for a, n in zip(arrays, own)] + [a[n:] for a, n in zip(arrays, own)])

    markers = [np.concatenate([np.arange(own_start[r], own_start[r + 1]), np.arange(bce_start[r], bce_start[r + 1])])
               for r in range(len(sets))]
    replica = np.empty(int(bce_start[-1]), dtype=np.int32)
    for r, index in enumerate(markers):
        replica[index] = r
    bodies = BodyMarkers(
        body=np.concatenate([s.bodies.body + body_start[r] for r, s in enumerate(sets)]).astype(np.int64),
        offsets=np.concatenate([s.bodies.offsets for s in sets]),
        normals=np.concatenate([s.bodies.normals for s in sets]),
        depths=np.concatenate([s.bodies.depths for s in sets]),
        start=np.concatenate([[0]] + [s.bodies.start[1:] + (bce_start[r] - bce_start[0]) for r, s in enumerate(sets)]),
    )
    stacked_set = MarkerSet(
        positions=stacked("positions"), velocities=stacked("velocities"), masses=stacked("masses"),
        kinds=stacked("kinds"), normals=stacked("normals"), depths=stacked("depths"),
        origin=first.origin, extent=first.extent, periodic=first.periodic, bodies=bodies,
    )
    layout = ReplicaLayout(replica=replica, markers=markers,
                           bodies=[range(int(body_start[r]), int(body_start[r + 1])) for r in range(len(sets))])
    return stacked_set, layout
