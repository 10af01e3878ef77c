"""Rigid bodies coupled through BCE markers (paper sections 2.2-2.3): Warp functions and kernels.

A body's BCE markers are the lattice sites of a shell below its surface (solver.geometry). Each
stage they are placed from the body's state (x = X + A r', v = V + w x A r'), take part in the
fluid's sums like wall markers, and the pair forces they receive, summed per body, give the force
and torque. Newton-Euler, Eqs. 12-17, with Euler parameters (unit quaternions, x y z w) advanced
in the body frame and renormalised every stage.
"""

import warp as wp

from .arithmetic import pair_sqrt
from .boundaries import BodyGeometry, distance_to_body
from .loads import load_record, record_position
from .neighbours import (MASK_WIDTH, CellGrid, cell_position, nearest_image, neighbour_mask, next_candidate,
                         stencil_segment)
from .sph import BODY, FLUID, SPHParams, kernel_gradient, no_slip_difference, no_slip_factor, pair_acceleration

wp.set_module_options({"enable_backward": False})

MOTION_FREE = wp.constant(0)
MOTION_NO_ROTATION = wp.constant(1)
MOTION_FIXED = wp.constant(2)
MOTION_LATERAL_HELD = wp.constant(3)
MOTION_LATERAL_HELD_NO_ROTATION = wp.constant(4)


@wp.func
def lateral_held(mode: int) -> bool:
    """Whether a body of motion ``mode`` keeps its lateral (y, z) position, translating along the flow (x) only."""
    return mode == MOTION_LATERAL_HELD or mode == MOTION_LATERAL_HELD_NO_ROTATION


@wp.func
def rotation_held(mode: int) -> bool:
    """Whether a body of motion ``mode`` keeps its orientation (angular velocity held at zero)."""
    return mode == MOTION_NO_ROTATION or mode == MOTION_LATERAL_HELD_NO_ROTATION


@wp.kernel
def place_bce_markers(grid: CellGrid, kind: wp.array(dtype=wp.int32), marker_id: wp.array(dtype=wp.int32),
                      first_bce: int, bce_body: wp.array(dtype=wp.int32), bce_offset: wp.array(dtype=wp.vec3),
                      bce_normal: wp.array(dtype=wp.vec3), body_position: wp.array(dtype=wp.vec3),
                      body_velocity: wp.array(dtype=wp.vec3), body_orientation: wp.array(dtype=wp.quat),
                      body_omega: wp.array(dtype=wp.vec3), body_accel: wp.array(dtype=wp.vec3),
                      body_alpha: wp.array(dtype=wp.vec3),
                      x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), surface_normal: wp.array(dtype=wp.vec3),
                      boundary_omega: wp.array(dtype=wp.vec3), boundary_accel: wp.array(dtype=wp.vec3)):
    """Position, velocity, surface normal, acceleration and the body's world angular velocity (for
    the no-slip extrapolation) of each BCE marker, from its body's state.

    body_omega is the angular velocity in the body frame (omega'); body_alpha the world-frame
    angular acceleration. A marker is placed at the periodic image nearest its last place, so that
    it keeps the image of the cell it was binned in (kernels.neighbours) when its body's centre
    wraps across a periodic face between two binnings.
    """
    i = wp.tid()
    if kind[i] != BODY:
        return
    b = marker_id[i] - first_bce
    k = bce_body[b]
    q = body_orientation[k]
    r = wp.quat_rotate(q, bce_offset[b])
    omega = wp.quat_rotate(q, body_omega[k])
    x[i] = nearest_image(grid, body_position[k] + r, x[i])
    v[i] = body_velocity[k] + wp.cross(omega, r)
    surface_normal[i] = wp.quat_rotate(q, bce_normal[b])
    boundary_omega[i] = omega
    boundary_accel[i] = body_accel[k] + wp.cross(body_alpha[k], r) + wp.cross(omega, wp.cross(omega, r))


@wp.kernel
def bce_fluid_forces(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                     velocity_density: wp.array(dtype=wp.vec4), transport_pressure: wp.array(dtype=wp.vec4),
                     kind: wp.array(dtype=wp.int32), marker_id: wp.array(dtype=wp.int32),
                     surface_depth: wp.array(dtype=float), boundary_omega: wp.array(dtype=wp.vec3),
                     bodies: BodyGeometry, params: SPHParams, bce_force: wp.array(dtype=wp.vec3),
                     bce_moment: wp.array(dtype=wp.vec3)):
    """Force of the fluid on each BCE marker (minus the pair forces it exerts on its fluid
    neighbours) and the moment of those pair forces about the marker, each taken at the midpoint
    of its pair, where the pair's stress acts (about the interface between marker and fluid).

    Each pair is evaluated with the same function and arguments as in fluid_rates, so momentum is
    exchanged exactly. Like the fluid's pair loops it reads the packed records (x, m), (v, rho) and
    (<v>, p / rho^2) of solver.state, one load each, and tests each stencil segment's candidates
    into a bit mask first (kernels.neighbours.neighbour_mask): few threads run this kernel (a
    body's BCE markers), each through every candidate, so it is bound by the latency of those loads.
    """
    j = wp.tid()
    if kind[j] != BODY:
        return
    b = marker_id[j] - bodies.first_bce
    body = bodies.bce_body[b]
    own = load_record(position_mass, j)
    xj = record_position(own)
    mj = own[3]
    motion = load_record(velocity_density, j)
    vj = record_position(motion)
    rhoj = motion[3]
    pj_over_rho2 = load_record(transport_pressure, j)[3]
    wj = boundary_omega[j]
    dj = surface_depth[j]
    force = wp.vec3(0.0)
    moment = wp.vec3(0.0)
    cp = cell_position(grid, xj)
    rep = replica[j]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xj, image, start, seg[1], params.support, j)
            while mask != wp.uint32(0):
                i, mask = next_candidate(start, mask)
                if kind[i] != FLUID:
                    continue
                fluid = load_record(position_mass, i)
                xi = record_position(fluid)
                xij = xi - xj - image
                r2 = wp.dot(xij, xij)
                grad = kernel_gradient(xij, pair_sqrt(r2), params)
                vr = load_record(velocity_density, i)
                beta = no_slip_factor(distance_to_body(grid, bodies, body, xi), dj, params)
                vij = no_slip_difference(record_position(vr) - vj, xij, beta, wj)
                acc = pair_acceleration(xij, r2, grad, vr[3], load_record(transport_pressure, i)[3], vij, rhoj,
                                        pj_over_rho2, mj, params)
                pair = acc * (-fluid[3])
                force += pair
                moment += wp.cross(xij * 0.5, pair)
    bce_force[b] = force
    bce_moment[b] = moment


@wp.kernel
def sum_body_loads(bce_start: wp.array(dtype=wp.int32), bce_force: wp.array(dtype=wp.vec3),
                   bce_moment: wp.array(dtype=wp.vec3), bce_offset: wp.array(dtype=wp.vec3),
                   body_orientation: wp.array(dtype=wp.quat), body_omega: wp.array(dtype=wp.vec3),
                   body_volume: wp.array(dtype=float), viscosity: float,
                   force: wp.array(dtype=wp.vec3), torque: wp.array(dtype=wp.vec3)):
    """Force and torque about the centre on each body: sums over its BCE markers of F_b and
    r_b x F_b + M_b (one thread a body, a fixed order, so the result is reproducible), plus the
    rotational traction the Laplacian viscous term leaves out.

    Eq. 6 discretises mu lap(v), whose stress is mu grad(v): on a no-slip rigid surface it misses
    mu grad(v)^T . n = -mu omega x n, the traction of the body's own rotation. Over a closed
    surface its torque integrates to -mu (3V - V) omega = -2 mu V omega for any shape (with
    int n r^T dS = V I), and its force to zero. Without it a sphere feels 2/3 of the Stokes torque
    8 pi mu a^3 omega and a free sphere in shear spins about 1.5 times too fast.
    """
    k = wp.tid()
    q = body_orientation[k]
    f = wp.vec3(0.0)
    t = wp.vec3(0.0)
    for b in range(bce_start[k], bce_start[k + 1]):
        fb = bce_force[b]
        f += fb
        t += wp.cross(wp.quat_rotate(q, bce_offset[b]), fb) + bce_moment[b]
    force[k] = f
    torque[k] = t - wp.quat_rotate(q, body_omega[k]) * (2.0 * viscosity * body_volume[k])


@wp.struct
class BodyParams:
    """Per-run constants of the bodies' integration: the periodic box, for wrapping centres."""

    origin: wp.vec3
    extent: wp.vec3
    periodic: wp.vec3i


@wp.func
def linear_acceleration(mode: int, planar: int, mass: float, load: wp.vec3) -> wp.vec3:
    """dV/dt = F / M (Eq. 12) under the body's motion constraints: planar bodies (cylinders) keep
    V_z = 0; "lateral_held" bodies translate along the flow (x) only."""
    a = load / mass
    if planar == 1:
        a = wp.vec3(a[0], a[1], 0.0)
    if lateral_held(mode):
        a = wp.vec3(a[0], 0.0, 0.0)
    return a


@wp.func
def angular_acceleration(planar: int, q: wp.quat, w: wp.vec3, inertia: wp.vec3, torque: wp.vec3) -> wp.vec3:
    """dw'/dt = J'^-1 (T' - w' x J' w') in the body frame (Eq. 14); planar bodies rotate about z only."""
    t_body = wp.quat_rotate_inv(q, torque)
    dw = wp.cw_div(t_body - wp.cross(w, wp.cw_mul(inertia, w)), inertia)
    if planar == 1:
        dw = wp.vec3(0.0, 0.0, dw[2])
    return dw


@wp.func
def orientation_rate(q: wp.quat, w: wp.vec3) -> wp.quat:
    """dq/dt = q (x) (w', 0) / 2, the quaternion form of Eq. 15."""
    return q * wp.quat(w[0], w[1], w[2], 0.0) * 0.5


@wp.func
def wrapped_centre(params: BodyParams, position: wp.vec3, wraps: wp.vec3i):
    """The centre wrapped into the periodic box and the wraps counted with it (the travel is unwrapped from them)."""
    count = wraps
    rel = position - params.origin
    for axis in range(3):
        if params.periodic[axis] == 1:
            shift = int(wp.floor(rel[axis] / params.extent[axis]))
            rel[axis] = rel[axis] - float(shift) * params.extent[axis]
            count[axis] = count[axis] + shift
    return rel + params.origin, count


@wp.kernel
def advance_bodies(params: BodyParams, body_replica: wp.array(dtype=wp.int32), active: wp.array(dtype=wp.int32),
                   motion: wp.array(dtype=wp.int32), planar: wp.array(dtype=wp.int32),
                   mass: wp.array(dtype=float), inertia: wp.array(dtype=wp.vec3),
                   drive_force: wp.array(dtype=wp.vec3), force: wp.array(dtype=wp.vec3),
                   torque: wp.array(dtype=wp.vec3), lub_force: wp.array(dtype=wp.vec3),
                   x0: wp.array(dtype=wp.vec3), wraps0: wp.array(dtype=wp.vec3i), v0: wp.array(dtype=wp.vec3),
                   q0: wp.array(dtype=wp.quat), w0: wp.array(dtype=wp.vec3),
                   time_step: wp.array(dtype=float), fraction: float,
                   x: wp.array(dtype=wp.vec3), wraps: wp.array(dtype=wp.vec3i), v: wp.array(dtype=wp.vec3),
                   q: wp.array(dtype=wp.quat), w: wp.array(dtype=wp.vec3),
                   accel: wp.array(dtype=wp.vec3), alpha: wp.array(dtype=wp.vec3)):
    """One explicit stage of Newton-Euler from the step's start state, rates at the current state.

    dV/dt = F / M (Eq. 12), dX/dt = V (13), dw'/dt (14) and dq/dt (15), q renormalised (16). F is
    the pair force (marker-wise lubrication included) plus sphere lubrication plus the driving
    pressure gradient's force; T the torque of the marker forces. "no_rotation" holds w = 0;
    "fixed" holds the body still; "lateral_held" keeps V_y = V_z = 0 (the body translates along
    the flow only, and the lateral force it feels is the lift at its position), with w = 0 too in
    "lateral_held_no_rotation"; planar bodies (cylinders) keep V_z = 0 and rotate about z only.
    Centres are wrapped into the periodic box, the wraps counted so the travel can be unwrapped.
    The stage spans ``fraction`` of the time step time_step[0] [s] (on the device, so that a
    captured step serves every time step). The bodies of a replica that is no longer active (it
    failed) stay as they are.
    """
    k = wp.tid()
    if active[body_replica[k]] == 0:
        return
    dt = fraction * time_step[0]
    mode = motion[k]
    if mode == MOTION_FIXED:
        x[k] = x0[k]
        wraps[k] = wraps0[k]
        v[k] = wp.vec3(0.0)
        q[k] = q0[k]
        w[k] = wp.vec3(0.0)
        accel[k] = wp.vec3(0.0)
        alpha[k] = wp.vec3(0.0)
        return
    a_lin = linear_acceleration(mode, planar[k], mass[k], force[k] + lub_force[k] + drive_force[k])
    centre, count = wrapped_centre(params, x0[k] + v[k] * dt, wraps0[k])
    v[k] = v0[k] + a_lin * dt
    accel[k] = a_lin
    x[k] = centre
    if lateral_held(mode):
        x[k] = wp.vec3(centre[0], x0[k][1], x0[k][2])  # exactly, without the round-off of the wrap
    wraps[k] = count
    if rotation_held(mode):
        q[k] = q0[k]
        w[k] = wp.vec3(0.0)
        alpha[k] = wp.vec3(0.0)
        return
    qk = q[k]
    dw = angular_acceleration(planar[k], qk, w[k], inertia[k], torque[k])
    q[k] = wp.normalize(q0[k] + orientation_rate(qk, w[k]) * dt)
    w[k] = w0[k] + dw * dt
    alpha[k] = wp.quat_rotate(qk, dw)


@wp.kernel
def advance_bodies_multistep(params: BodyParams, body_replica: wp.array(dtype=wp.int32),
                             active: wp.array(dtype=wp.int32), motion: wp.array(dtype=wp.int32),
                             planar: wp.array(dtype=wp.int32), mass: wp.array(dtype=float),
                             inertia: wp.array(dtype=wp.vec3), drive_force: wp.array(dtype=wp.vec3),
                             force: wp.array(dtype=wp.vec3), torque: wp.array(dtype=wp.vec3),
                             lub_force: wp.array(dtype=wp.vec3), time_step: wp.array(dtype=float),
                             weights: wp.array(dtype=float),
                             load_1: wp.array(dtype=wp.vec3), load_2: wp.array(dtype=wp.vec3),
                             torque_1: wp.array(dtype=wp.vec3), torque_2: wp.array(dtype=wp.vec3),
                             dw_1: wp.array(dtype=wp.vec3), dw_2: wp.array(dtype=wp.vec3),
                             dq_1: wp.array(dtype=wp.quat), dq_2: wp.array(dtype=wp.quat),
                             x: wp.array(dtype=wp.vec3), wraps: wp.array(dtype=wp.vec3i), v: wp.array(dtype=wp.vec3),
                             q: wp.array(dtype=wp.quat), w: wp.array(dtype=wp.vec3),
                             accel: wp.array(dtype=wp.vec3), alpha: wp.array(dtype=wp.vec3),
                             impulse: wp.array(dtype=wp.vec3), angular_impulse: wp.array(dtype=wp.vec3)):
    """One Adams-Bashforth step of Newton-Euler in place (the fluid's scheme, sph.advance_fluid_multistep).

    V takes V + dt F_w / M with F_w = w0 F + w1 F_1 + w2 F_2 the weighted load (pair force, sphere
    lubrication and drive, as in advance_bodies) of now and the two steps before; w' and q take
    y + dt (w0 f + w1 f_1 + w2 f_2) of their rates (Eqs. 14-15); the centre takes X + dt V +
    dt^2 / 2 F / M; q is renormalised. The histories then move one step back. The impulses add
    dt F_w and dt T_w, the loads that advanced the body, so a sample interval's mean force is its
    momentum change (as with accumulate_impulse for the midpoint rule). The motion modes and the
    wrapping are those of advance_bodies; dt = time_step[0] [s], ``weights`` on the device.
    """
    k = wp.tid()
    if active[body_replica[k]] == 0:
        return
    dt = time_step[0]
    w0 = weights[0]
    w1 = weights[1]
    w2 = weights[2]
    load = force[k] + lub_force[k] + drive_force[k]
    l1 = load_1[k]
    t1 = torque_1[k]
    load_w = load * w0 + l1 * w1 + load_2[k] * w2
    torque_w = torque[k] * w0 + t1 * w1 + torque_2[k] * w2
    load_2[k] = l1
    load_1[k] = load
    torque_2[k] = t1
    torque_1[k] = torque[k]
    impulse[k] = impulse[k] + load_w * dt
    angular_impulse[k] = angular_impulse[k] + torque_w * dt
    mode = motion[k]
    if mode == MOTION_FIXED:
        v[k] = wp.vec3(0.0)
        w[k] = wp.vec3(0.0)
        accel[k] = wp.vec3(0.0)
        alpha[k] = wp.vec3(0.0)
        return
    a_lin = linear_acceleration(mode, planar[k], mass[k], load)
    x_start = x[k]
    centre, count = wrapped_centre(params, x_start + v[k] * dt + a_lin * (0.5 * dt * dt), wraps[k])
    v[k] = v[k] + linear_acceleration(mode, planar[k], mass[k], load_w) * dt
    accel[k] = a_lin
    x[k] = centre
    if lateral_held(mode):
        x[k] = wp.vec3(centre[0], x_start[1], x_start[2])  # exactly, without the round-off of the wrap
    wraps[k] = count
    if rotation_held(mode):
        w[k] = wp.vec3(0.0)
        alpha[k] = wp.vec3(0.0)
        return
    qk = q[k]
    wk = w[k]
    dw = angular_acceleration(planar[k], qk, wk, inertia[k], torque[k])
    dq = orientation_rate(qk, wk)
    dwa = dw_1[k]
    dqa = dq_1[k]
    q[k] = wp.normalize(qk + (dq * w0 + dqa * w1 + dq_2[k] * w2) * dt)
    w[k] = wk + (dw * w0 + dwa * w1 + dw_2[k] * w2) * dt
    dw_2[k] = dwa
    dw_1[k] = dw
    dq_2[k] = dqa
    dq_1[k] = dq
    alpha[k] = wp.quat_rotate(qk, dw)


@wp.kernel
def accumulate_impulse(force: wp.array(dtype=wp.vec3), lub_force: wp.array(dtype=wp.vec3),
                       drive_force: wp.array(dtype=wp.vec3), torque: wp.array(dtype=wp.vec3),
                       time_step: wp.array(dtype=float), impulse: wp.array(dtype=wp.vec3), angular_impulse: wp.array(dtype=wp.vec3)):
    """Adds one midpoint-rule step's impulse, dt F and dt T with the loads of the step's last
    (midpoint) stage, the loads that advanced the body over the step, to each body's running sums
    [N s], [N m s]; dt = time_step[0] [s]. (advance_bodies_multistep adds its own.)"""
    k = wp.tid()
    dt = time_step[0]
    impulse[k] = impulse[k] + (force[k] + lub_force[k] + drive_force[k]) * dt
    angular_impulse[k] = angular_impulse[k] + torque[k] * dt
