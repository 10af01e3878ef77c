"""Random initial positions and orientations of bodies, without overlap, from a replica's seed.

Centres are uniform over the admissible region (per unit cross-section area, so a uniform
suspension is flat in r; and along the periodic axis); a body keeps at least ``gap`` [m] from the
walls and from every other body (bounding spheres, minimum image across periodic faces).
Ellipsoids get orientations uniform on SO(3); spheres and cylinders keep the identity (a
cylinder's only allowed rotation, about its own axis, is a symmetry). Only arithmetic and square
roots act on the random draws, so positions are bitwise the same on every machine.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from solver.config import BodyConfig, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig
from solver import shapes

#: Random draws tried for each body before the placement is declared impossible.
TRIES_PER_BODY = 2000


class PlacementError(ValueError):
    """The requested bodies do not fit; ``rule`` says why (the caller adds the file and key)."""

    def __init__(self, rule: str, key: str = "count"):
        super().__init__(rule)
        self.rule, self.key = rule, key


def rounded(x: float) -> float:
    """``x`` to 12 significant digits: the canonical form of a derived number in a run's config."""
    return float(f"{x:.12g}")


def placement_rng(seed: int) -> np.random.Generator:
    """The placement's random numbers: the first child of the run's SeedSequence (the solver's
    jitter draws from the sequence itself, so the two never share a stream)."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


def fluid_volume(config: SimulationConfig) -> float:
    """Volume of the periodic fluid domain [m^3]."""
    d = config.domain
    if isinstance(d, PipeDomain):
        return math.pi * d.radius**2 * d.length
    if isinstance(d, ChannelDomain):
        return d.width * d.length * d.depth
    if isinstance(d, DuctDomain):
        return d.width**2 * d.length
    raise TypeError(f"bodies are placed in pipes, channels and ducts, not a {d.kind}")


def body_volume(config: SimulationConfig, body: BodyConfig) -> float:
    """Volume of one body [m^3] (a cylinder spans the channel's depth)."""
    depth = config.domain.depth if body.shape == "cylinder" else None
    return shapes.volume(body.shape, body.radii, depth)


def count_for_volume_fraction(config: SimulationConfig, body: BodyConfig, phi: float) -> int:
    """Bodies that fill the fraction ``phi`` of the fluid domain, to the nearest whole body."""
    n = round(phi * fluid_volume(config) / body_volume(config, body))
    if n < 1:
        raise PlacementError(f"volume fraction {phi:g} holds no whole body in this domain "
                             f"({fluid_volume(config) / body_volume(config, body):.3g} body volumes)")
    return n


def random_quaternion(rng: np.random.Generator) -> tuple[float, float, float, float]:
    """A unit quaternion (x, y, z, w) uniform on the 3-sphere, i.e. a rotation uniform on SO(3)."""
    while True:
        q = 2.0 * rng.random(4) - 1.0
        n2 = float(q @ q)
        if 1e-6 < n2 <= 1.0:
            q = q / math.sqrt(n2)
            return tuple(float(c) for c in (q if q[3] >= 0 else -q))


def _unit_disc(rng: np.random.Generator) -> tuple[float, float]:
    """A point uniform in the unit disc (by rejection from the square)."""
    while True:
        u, v = 2.0 * rng.random(2) - 1.0
        if u * u + v * v <= 1.0:
            return float(u), float(v)


def _extents(body: BodyConfig, q) -> np.ndarray:
    """M = A diag(r^2) A^T: a unit direction n reaches sqrt(n.M.n) from the centre [m^2]."""
    if body.shape == "cylinder":
        return np.diag([body.radii[0] ** 2, body.radii[0] ** 2, 0.0])
    a = shapes.rotation_matrix(q)
    return a @ np.diag(np.square(body.radii)) @ a.T


def _draw_centre(config, m: np.ndarray, gap: float, lateral: float | None, rng) -> tuple[float, float, float]:
    """A centre uniform over where a body of extent matrix ``m`` keeps ``gap`` from the walls."""
    d = config.domain
    x = float(rng.random()) * d.length
    if isinstance(d, PipeDomain):
        a, b, c = m[1, 1], m[1, 2], m[2, 2]
        reach = math.sqrt(0.5 * (a + c) + math.sqrt(0.25 * (a - c) ** 2 + b * b))  # largest eigenvalue of m's y-z block
        room = d.radius - reach - gap
        if room < 0 or (lateral is not None and lateral * d.radius > room):
            limit = f"r/R <= {max(room, 0) / d.radius:.4g}"
            raise PlacementError(f"a body reaching {reach:.4g} m across, {gap:.4g} m from the wall, needs {limit}",
                                 "lateral_position" if lateral is not None and room >= 0 else "count")
        if lateral is None:
            u, v = _unit_disc(rng)
            return x, room * u, room * v
        while True:
            u, v = _unit_disc(rng)
            norm = math.sqrt(u * u + v * v)
            if norm > 1e-6:
                r = lateral * d.radius
                return x, r * u / norm, r * v / norm
    lo = [math.sqrt(m[k, k]) + gap for k in range(3)]
    hi = [d.width - lo[k] for k in range(3)]
    if lo[1] > hi[1] or (isinstance(d, DuctDomain) and lo[2] > hi[2]):
        raise PlacementError(f"a body of half-extent {lo[1] - gap:.4g} m, {gap:.4g} m from each wall, "
                             f"does not fit the width {d.width:g} m")
    if lateral is not None:
        y = lateral * d.width
        if not lo[1] <= y <= hi[1]:
            raise PlacementError(f"y/w must lie in [{lo[1] / d.width:.4g}, {hi[1] / d.width:.4g}] for this body and gap",
                                 "lateral_position")
    else:
        y = lo[1] + float(rng.random()) * (hi[1] - lo[1])
    if isinstance(d, ChannelDomain):
        return x, y, float(rng.random()) * d.depth
    return x, y, lo[2] + float(rng.random()) * (hi[2] - lo[2])


def place_bodies(config: SimulationConfig, body: BodyConfig, count: int, gap: float,
                 lateral_position: float | None, rng: np.random.Generator) -> tuple[BodyConfig, ...]:
    """``count`` copies of ``body`` at random, non-overlapping positions in ``config``'s domain.

    gap: least distance between a body and a wall or another body's bounding sphere [m];
    lateral_position: a fixed initial r/R (pipe) or y/w (channel), else uniform.
    Raises PlacementError when a body finds no place after TRIES_PER_BODY draws.
    """
    d = config.domain
    periods = np.array([d.length, 0.0, d.depth if isinstance(d, ChannelDomain) else 0.0])
    bound = shapes.bounding_radius(body.shape, body.radii)
    centres = np.zeros((0, 3))
    placed: list[BodyConfig] = []
    for k in range(count):
        for _ in range(TRIES_PER_BODY):
            q = random_quaternion(rng) if body.shape == "ellipsoid" else (0.0, 0.0, 0.0, 1.0)
            centre = np.array(_draw_centre(config, _extents(body, q), gap, lateral_position, rng))
            sep = centres - centre
            for axis in (0, 2):
                if periods[axis] > 0:
                    sep[:, axis] -= periods[axis] * np.round(sep[:, axis] / periods[axis])
            if body.shape == "cylinder":
                sep[:, 2] = 0.0
            if len(centres) == 0 or np.min(np.sqrt(np.sum(sep * sep, axis=1))) >= 2 * bound + gap:
                break
        else:
            raise PlacementError(f"placed only {k} of {count} bodies after {TRIES_PER_BODY} random draws for the "
                                 f"next one (gap {gap:.4g} m from walls and each other); ask for fewer bodies, a "
                                 f"smaller gap or a longer domain")
        centres = np.vstack([centres, centre])
        position = [rounded(c) for c in centre]
        if position[0] >= d.length:
            position[0] = rounded(position[0] - d.length)
        if body.shape == "cylinder":
            position[2] = rounded(0.5 * d.depth)
        placed.append(dataclasses.replace(body, position=tuple(position), orientation=tuple(rounded(c) for c in q)))
    return tuple(placed)
