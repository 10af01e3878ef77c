"""Geometry of walls and bodies for the boundary conditions: Warp structs and distance functions.

The no-slip extrapolation needs each fluid marker's distance from the surface a boundary marker
belongs to. Walls: planes (channel, duct; the boundary marker's own plane) and the pipe's
cylinder r = R. Bodies: their signed distance functions in the body frame (exact for spheres and
cylinders, the first-order estimate of solver.shapes for ellipsoids).
"""

import warp as wp

from .neighbours import CellGrid, separation

wp.set_module_options({"enable_backward": False})

SHAPE_SPHERE = wp.constant(0)
SHAPE_ELLIPSOID = wp.constant(1)
SHAPE_CYLINDER = wp.constant(2)

WALLS_NONE = wp.constant(0)
WALLS_CHANNEL = wp.constant(1)
WALLS_PIPE = wp.constant(2)
WALLS_DUCT = wp.constant(3)


@wp.struct
class WallGeometry:
    """The domain's walls: kind (WALLS_*), width w (channel gap, duct side) [m], radius R (pipe) [m]."""

    kind: int
    width: float
    radius: float


@wp.struct
class BodyGeometry:
    """Where to find a BCE marker's body: marker index of the first BCE marker, each BCE marker's
    body, and every body's centre [m], orientation, shape (SHAPE_*) and semi-axes [m]."""

    first_bce: int
    bce_body: wp.array(dtype=wp.int32)
    position: wp.array(dtype=wp.vec3)
    orientation: wp.array(dtype=wp.quat)
    shape: wp.array(dtype=wp.int32)
    radii: wp.array(dtype=wp.vec3)


@wp.func
def body_signed_distance(shape: int, radii: wp.vec3, p: wp.vec3) -> float:
    """Signed distance of body-frame point p from the body's surface (negative inside) [m]."""
    if shape == SHAPE_SPHERE:
        return wp.length(p) - radii[0]
    if shape == SHAPE_CYLINDER:
        return wp.sqrt(p[0] * p[0] + p[1] * p[1]) - radii[0]
    k0 = wp.length(wp.cw_div(p, radii))
    k1 = wp.length(wp.cw_div(p, wp.cw_mul(radii, radii)))
    return (k0 - 1.0) * k0 / wp.max(k1, 1.0e-30)


@wp.func
def distance_to_body(grid: CellGrid, bodies: BodyGeometry, body: int, x: wp.vec3) -> float:
    """Distance of world point x from the surface of ``body`` (negative inside) [m]."""
    rel = separation(grid, x, bodies.position[body])
    local = wp.quat_rotate_inv(bodies.orientation[body], rel)
    return body_signed_distance(bodies.shape[body], bodies.radii[body], local)


@wp.func
def distance_to_wall(walls: WallGeometry, x: wp.vec3, xij: wp.vec3, normal_j: wp.vec3, depth_j: float) -> float:
    """Distance of fluid point x from the wall that boundary marker j (at separation -xij from x,
    depth depth_j behind the surface of normal normal_j) belongs to [m]: the pipe's cylinder
    exactly, else the marker's own plane."""
    if walls.kind == WALLS_PIPE:
        return walls.radius - wp.sqrt(x[1] * x[1] + x[2] * x[2])
    return wp.dot(normal_j, xij) - depth_j
