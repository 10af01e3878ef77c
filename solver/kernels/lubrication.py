"""Short-range lubrication between bodies and walls (paper section 2.4): Warp functions and kernels.

Spheres, against spheres and walls: the normal lubrication force of Eq. 18 (Ladd 1997),
F_i = -6 pi mu (a_i a_j / (a_i + a_j))^2 (1/s - 1/Delta_c) ((V_i - V_j) . n) n for a gap s below
Delta_c (a wall is a sphere of infinite radius: the factor becomes a_i^2). Other shapes, and a
sphere facing one: the marker-wise Eq. 19 between BCE markers of different bodies (and between a
body's BCE markers and wall markers), f = -(3/2) pi mu h^2 (1/s* - 1/Delta_c) (v_ij . n) n with s*
the gap between the two markers' surfaces, over the pairs within the kernel support (the paper's
neighbour lists, section 2.5). Gaps are floored at a hundredth of Delta_c so the force
stays finite; an actual overlap is caught by the health check.
"""

import warp as wp

from .boundaries import SHAPE_SPHERE, WALLS_CHANNEL, WALLS_DUCT, WALLS_PIPE, WallGeometry
from .neighbours import CellGrid, cell_position, separation, stencil_segment
from .sph import BODY, WALL

wp.set_module_options({"enable_backward": False})

MIN_GAP_FRACTION = wp.constant(0.01)


@wp.func
def lubrication_coefficient(effective_radius: float, gap: float, cutoff: float, viscosity: float) -> float:
    """6 pi mu a_eff^2 (1/s - 1/Delta_c) of Eq. 18 for gap s < Delta_c, else 0 [N s/m]."""
    if gap >= cutoff:
        return 0.0
    s = wp.max(gap, MIN_GAP_FRACTION * cutoff)
    return 6.0 * wp.pi * viscosity * effective_radius * effective_radius * (1.0 / s - 1.0 / cutoff)


@wp.func
def wall_lubrication(radius: float, gap: float, towards_wall: wp.vec3, velocity: wp.vec3, cutoff: float,
                     viscosity: float) -> wp.vec3:
    """Eq. 18 against a wall at rest along its normal: a_eff = a, n the unit vector toward the wall."""
    c = lubrication_coefficient(radius, gap, cutoff, viscosity)
    return towards_wall * (-c * wp.dot(velocity, towards_wall))


@wp.kernel
def sphere_lubrication(grid: CellGrid, walls: WallGeometry, body_replica: wp.array(dtype=wp.int32),
                       shape: wp.array(dtype=wp.int32), radii: wp.array(dtype=wp.vec3),
                       position: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3), count: int,
                       cutoff: float, viscosity: float, lub_force: wp.array(dtype=wp.vec3)):
    """Eq. 18 on each sphere from every other sphere of its replica and from the walls (one thread a body)."""
    k = wp.tid()
    force = wp.vec3(0.0)
    if shape[k] == SHAPE_SPHERE:
        xk = position[k]
        vk = velocity[k]
        ak = radii[k][0]
        for j in range(count):
            if j == k or shape[j] != SHAPE_SPHERE or body_replica[j] != body_replica[k]:
                continue
            sep = separation(grid, position[j], xk)
            dist = wp.length(sep)
            aj = radii[j][0]
            n = sep / dist
            c = lubrication_coefficient(ak * aj / (ak + aj), dist - ak - aj, cutoff, viscosity)
            force -= n * (c * wp.dot(vk - velocity[j], n))
        if walls.kind == WALLS_CHANNEL or walls.kind == WALLS_DUCT:
            force += wall_lubrication(ak, xk[1] - ak, wp.vec3(0.0, -1.0, 0.0), vk, cutoff, viscosity)
            force += wall_lubrication(ak, walls.width - xk[1] - ak, wp.vec3(0.0, 1.0, 0.0), vk, cutoff, viscosity)
        if walls.kind == WALLS_DUCT:
            force += wall_lubrication(ak, xk[2] - ak, wp.vec3(0.0, 0.0, -1.0), vk, cutoff, viscosity)
            force += wall_lubrication(ak, walls.width - xk[2] - ak, wp.vec3(0.0, 0.0, 1.0), vk, cutoff, viscosity)
        if walls.kind == WALLS_PIPE:
            r = wp.sqrt(xk[1] * xk[1] + xk[2] * xk[2])
            if r > 0.0:
                outward = wp.vec3(0.0, xk[1] / r, xk[2] / r)
                force += wall_lubrication(ak, walls.radius - r - ak, outward, vk, cutoff, viscosity)
    lub_force[k] = force


@wp.kernel
def marker_lubrication(grid: CellGrid, x: wp.array(dtype=wp.vec3), replica: wp.array(dtype=wp.int32),
                       v: wp.array(dtype=wp.vec3),
                       kind: wp.array(dtype=wp.int32), marker_id: wp.array(dtype=wp.int32), first_bce: int,
                       bce_body: wp.array(dtype=wp.int32), body_shape: wp.array(dtype=wp.int32),
                       surface_depth: wp.array(dtype=float), h: float, support: float, cutoff: float,
                       viscosity: float, bce_force: wp.array(dtype=wp.vec3)):
    """Eq. 19, added to each BCE marker's force: pairs within the kernel support ``support`` [m] with
    markers of another body when either body is not a sphere, and with wall markers when this body
    is not a sphere. Between spheres and walls alone it adds nothing (Eq. 18 serves them)."""
    i = wp.tid()
    if kind[i] != BODY:
        return
    b = marker_id[i] - first_bce
    own = bce_body[b]
    own_sphere = body_shape[own] == SHAPE_SPHERE
    xi = x[i]
    di = surface_depth[i]
    coeff = 1.5 * wp.pi * viscosity * h * h
    force = wp.vec3(0.0)
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for j in range(seg[0], seg[1]):
            kj = kind[j]
            if kj == BODY:
                other = bce_body[marker_id[j] - first_bce]
                if other == own or (own_sphere and body_shape[other] == SHAPE_SPHERE):
                    continue
            elif kj == WALL:
                if own_sphere:
                    continue
            else:
                continue
            xij = xi - x[j] + image
            dist = wp.length(xij)
            gap = dist - di - surface_depth[j]
            if gap >= cutoff or dist <= 0.0 or dist >= support:
                continue
            n = xij / dist
            g = wp.max(gap, MIN_GAP_FRACTION * cutoff)
            force -= n * (coeff * (1.0 / g - 1.0 / cutoff) * wp.dot(v[i] - v[j], n))
    bce_force[b] = bce_force[b] + force


@wp.kernel
def bodies_through_walls(walls: WallGeometry, kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                         x: wp.array(dtype=wp.vec3), surface_normal: wp.array(dtype=wp.vec3),
                         surface_depth: wp.array(dtype=float), flag: wp.array(dtype=float)):
    """Sets flag[r] = 1 if the surface point of any BCE marker of replica r lies beyond a wall."""
    i = wp.tid()
    if kind[i] != BODY:
        return
    p = x[i] + surface_normal[i] * surface_depth[i]
    outside = False
    if walls.kind == WALLS_CHANNEL or walls.kind == WALLS_DUCT:
        outside = p[1] < 0.0 or p[1] > walls.width
    if walls.kind == WALLS_DUCT:
        outside = outside or p[2] < 0.0 or p[2] > walls.width
    if walls.kind == WALLS_PIPE:
        outside = p[1] * p[1] + p[2] * p[2] > walls.radius * walls.radius
    if outside:
        flag[replica[i]] = 1.0
