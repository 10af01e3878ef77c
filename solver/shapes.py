"""Rigid body shapes as small pure functions: volume, inertia, extent and signed distance (numpy).

Shapes, in the body's own frame: "sphere" (radius a), "ellipsoid" (semi-axes a, b, c along the
body's x, y, z), "cylinder" (circular, radius a, axis along the body's z, spanning the periodic
depth of a channel: the paper's 2D cases). Quaternions are (x, y, z, w), as in Warp.
"""

from __future__ import annotations

import numpy as np

SHAPES = ("sphere", "ellipsoid", "cylinder")


def rotation_matrix(q) -> np.ndarray:
    """A(q): body-frame vectors to world-frame vectors, for a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def volume(shape: str, radii, length: float | None = None) -> float:
    """Volume [m^3]; a cylinder needs its ``length`` (the channel's periodic depth)."""
    a, b, c = radii
    if shape == "cylinder":
        return np.pi * a * a * length
    return 4.0 / 3.0 * np.pi * a * b * c


def principal_inertia(shape: str, radii, mass: float, length: float | None = None) -> np.ndarray:
    """Moments of inertia about the body's own axes through its centre [kg m^2]."""
    a, b, c = radii
    if shape == "cylinder":
        transverse = mass * (3 * a * a + length * length) / 12.0
        return np.array([transverse, transverse, 0.5 * mass * a * a])
    return mass / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def half_extent(shape: str, radii, q, direction) -> float:
    """Distance from the centre to the body's farthest point along a world unit ``direction`` [m].

    For a cylinder only the part of ``direction`` across its axis counts (it spans the depth).
    """
    n_body = rotation_matrix(q).T @ np.asarray(direction, dtype=float)
    if shape == "cylinder":
        return radii[0] * float(np.hypot(n_body[0], n_body[1]))
    return float(np.sqrt(np.sum((np.asarray(radii) * n_body) ** 2)))


def extent_in_plane(shape: str, radii, q, axis_a: int, axis_b: int) -> float:
    """Largest half-extent over world directions in the plane of two axes (the pipe's cross-section) [m]."""
    theta = np.linspace(0, np.pi, 181)
    best = 0.0
    for t in theta:
        d = np.zeros(3)
        d[axis_a], d[axis_b] = np.cos(t), np.sin(t)
        best = max(best, half_extent(shape, radii, q, d))
    return best


def bounding_radius(shape: str, radii) -> float:
    """Radius of the smallest centred sphere (a cylinder: circle) holding the body [m]."""
    return float(radii[0]) if shape == "cylinder" else float(max(radii))


def signed_distance(shape: str, radii, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance to the surface (negative inside) and outward unit normal, body frame.

    Exact for spheres and cylinders; for ellipsoids the first-order estimate
    (|p/r| - 1) |p/r| / |p/r^2| (exact on the surface and along the axes), with the normal the
    gradient of the implicit function.
    """
    p = np.asarray(points, dtype=float)
    r = np.asarray(radii, dtype=float)
    if shape == "cylinder":
        rho = np.hypot(p[:, 0], p[:, 1])
        normal = np.zeros_like(p)
        safe = np.maximum(rho, 1e-30)
        normal[:, 0], normal[:, 1] = p[:, 0] / safe, p[:, 1] / safe
        return rho - r[0], normal
    if shape == "sphere":
        dist = np.linalg.norm(p, axis=1)
        return dist - r[0], p / np.maximum(dist, 1e-30)[:, None]
    k0 = np.linalg.norm(p / r, axis=1)
    k1 = np.linalg.norm(p / r**2, axis=1)
    grad = p / r**2
    normal = grad / np.maximum(np.linalg.norm(grad, axis=1), 1e-30)[:, None]
    return (k0 - 1.0) * k0 / np.maximum(k1, 1e-30), normal
