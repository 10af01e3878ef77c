"""Weakly compressible SPH (paper section 2.1) as Warp functions and kernels.

Markers of every kind live in one cell-sorted set of arrays; ``kind`` tells fluid (0) from
boundary (BCE) markers (> 0). Fluid markers carry the state that is integrated; boundary markers
move with their wall or body. Before each force evaluation a boundary marker takes a pressure and
density extrapolated from the fluid around it (Adami, Hu & Adams 2012, JCP 231, Eq. 27), so that
Eqs. 4-5 see a full kernel support next to a wall. In the viscous term of Eq. 6 a fluid-boundary
pair uses the velocity difference beta (v_a - v_w), beta = min(beta_max, 1 + d_w / d_a), with
d_w, d_a the distances of the boundary and fluid marker from the wall surface (Morris, Fox & Zhu
1997, JCP 136, Eq. 31): the no-slip condition then holds at the surface itself. d_a is the fluid
marker's exact distance from the surface (kernels.boundaries), which matters on bodies only a few
spacings across. For a rotating body the same extrapolation is applied to the fluid's velocity
relative to the body's rigid motion, which adds -(beta - 1) omega x x_aw (no_slip_difference).

The kernel W is the paper's cubic spline (Eq. 1) or, by FluidConfig.kernel, Wendland C2, which
has no pairing instability (Dehnen & Aly 2012, MNRAS 425, 1068); both reach to 2h
(kernel_value, kernel_gradient).

The costly pair loops (XSPH, continuity and momentum, boundary extrapolation, Shepard) read the
packed marker records of solver.state, one 16-byte load each (kernels.loads). They test each
stencil segment's candidates into a bit mask of those within the support first, then evaluate the
set bits in order (kernels.neighbours.neighbour_mask), so that the lanes of a GPU warp do not run
the pair body at every candidate where any lane has a neighbour (about 81 neighbours among 270
candidates). Each marker's sums keep the candidates' order, so the rates are those of a loop that
evaluates each candidate as it comes, to the bit. On an H200 the masks took the rate evaluation at
1e6 markers from 2.63 to 2.45 ms, less than the 2x their idea promised
(reports/benchmarks/h200_packed_records_mask_before_after.json). A form that gathered the
neighbours into a per-thread index vector instead took 2.4x as long on an H100 (local memory;
reports/benchmarks/h100_pair_loops_before_after.json). The two costliest loops are compiled with a
register cap (48 for XSPH, 64 for continuity and momentum): on an H200 at daeac73 that left their
rates bitwise equal and took a step at 1e6 markers from 5.69 to 5.25 ms, 7.63 to 7.09 ms on the
Segre-Silberberg channel (reports/benchmarks/h200_register_caps_before_after.json).
"""

import warp as wp

# Forward-only kernels: no adjoints are compiled (half the compile time).
wp.set_module_options({"enable_backward": False})

from .arithmetic import pair_div, pair_sqrt
from .loads import load_record, record_position
from .boundaries import BodyGeometry, WallGeometry, distance_to_body, distance_to_wall
from .neighbours import (MASK_WIDTH, CellGrid, cell_position, neighbour_mask, next_candidate, stencil_segment,
                         wrap_position)

FLUID = wp.constant(0)
WALL = wp.constant(1)
BODY = wp.constant(2)


@wp.struct
class SPHParams:
    """Constants of the SPH discretisation.

    h: smoothing length [m]; inv_h: 1 / h [1/m] (the pair loops multiply by it instead of dividing
    by h); support: kernel support 2h [m]; wendland: the kernel, 0 for the cubic spline of Eq. 1 and
    1 for Wendland C2 (FluidConfig.kernel) [1]; kernel_norm: the chosen kernel's normalisation,
    1 / (4 pi h^3) for the spline and 21 / (16 pi h^3) for Wendland C2 [1/m^3];
    rho0: reference density [kg/m^3]; eos_scale: c_s^2 rho0 / gamma of Eq. 7 [Pa];
    gamma: Tait exponent [1]; background_pressure [Pa]; viscosity: mu [Pa s];
    eps_h2: epsilon h^2 of Eq. 6 [m^2]; xsph: zeta of Eq. 11 [1];
    max_slip_factor: beta_max of the no-slip extrapolation [1];
    density_diffusion: delta h c_s of the density diffusion term (fluid_rates) [m^2/s].
    """

    h: float
    inv_h: float
    support: float
    wendland: int
    kernel_norm: float
    rho0: float
    eos_scale: float
    gamma: float
    background_pressure: float
    viscosity: float
    eps_h2: float
    xsph: float
    max_slip_factor: float
    density_diffusion: float


@wp.func
def kernel_value(r: float, p: SPHParams) -> float:
    """W(q, h) at q = r / h [1/m^3]: the cubic spline of Eq. 1, or where p.wendland is 1 Wendland C2,
    21 / (16 pi h^3) (1 - q/2)^4 (2q + 1) for q < 2 (Dehnen & Aly 2012, MNRAS 425, 1068)."""
    q = r * p.inv_h
    if q >= 2.0:
        return 0.0
    if p.wendland == 1:
        u = 1.0 - 0.5 * q
        u2 = u * u
        return p.kernel_norm * u2 * u2 * (2.0 * q + 1.0)
    t2 = 2.0 - q
    w = t2 * t2 * t2
    if q < 1.0:
        t1 = 1.0 - q
        w = w - 4.0 * t1 * t1 * t1
    return p.kernel_norm * w


@wp.func
def kernel_gradient(xab: wp.vec3, r: float, p: SPHParams) -> wp.vec3:
    """grad_a W_ab of kernel_value's kernel for separation x_ab = x_a - x_b at distance r [1/m^4].

    The cubic spline's is x_ab (dW/dr) / r, one division per pair (by r, approximate on a GPU:
    kernels.arithmetic), 0/0 at r = 0: it needs r > 0. Wendland C2's is
    x_ab (-5 kernel_norm (1 - q/2)^3) / h^2, with no division: finite, and zero, at r = 0 too.
    h enters through 1/h.
    """
    q = r * p.inv_h
    if q >= 2.0:
        return wp.vec3(0.0)
    if p.wendland == 1:
        u = 1.0 - 0.5 * q
        return xab * (-5.0 * p.kernel_norm * u * u * u * p.inv_h * p.inv_h)
    t2 = 2.0 - q
    dw = -3.0 * t2 * t2
    if q < 1.0:
        t1 = 1.0 - q
        dw = dw + 12.0 * t1 * t1
    return xab * pair_div(p.kernel_norm * p.inv_h * dw, r)


@wp.func
def tait_pressure(rho: float, p: SPHParams) -> float:
    """Pressure of the Tait equation of state, Eq. 7, plus the background pressure [Pa]."""
    return p.eos_scale * (wp.pow(rho / p.rho0, p.gamma) - 1.0) + p.background_pressure


@wp.func
def tait_density(pressure: float, p: SPHParams) -> float:
    """Density at which Eq. 7 gives ``pressure`` (the inverse of tait_pressure) [kg/m^3]."""
    ratio = wp.max((pressure - p.background_pressure) / p.eos_scale + 1.0, 1.0e-3)
    return p.rho0 * wp.pow(ratio, 1.0 / p.gamma)


@wp.func
def pressure_over_density_squared(pressure: float, rho: float) -> float:
    """p / rho^2, the factor of Eq. 5's pressure term; once per marker, so that no pair divides for it."""
    return pressure / (rho * rho)


@wp.kernel
def equation_of_state(kind: wp.array(dtype=wp.int32), rho: wp.array(dtype=float), params: SPHParams,
                      pressure: wp.array(dtype=float), pressure_over_rho2: wp.array(dtype=float)):
    """Pressure of every fluid marker from its density (Eq. 7), and p / rho^2, once per marker."""
    i = wp.tid()
    if kind[i] == FLUID:
        p = tait_pressure(rho[i], params)
        pressure[i] = p
        pressure_over_rho2[i] = pressure_over_density_squared(p, rho[i])


@wp.kernel
def extrapolate_boundary(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                         rho: wp.array(dtype=float), kind: wp.array(dtype=wp.int32),
                         boundary_accel: wp.array(dtype=wp.vec3), params: SPHParams,
                         body_force: wp.array(dtype=wp.vec3), pressure: wp.array(dtype=float),
                         density: wp.array(dtype=float), pressure_over_rho2: wp.array(dtype=float)):
    """Pressure, density and p / rho^2 of each boundary marker from its fluid neighbours.

    p_w = (sum_f p_f W + (f - a_w) . sum_f rho_f x_wf W) / sum_f W (Adami et al. 2012, Eq. 27) and
    rho_w from Eq. 7 inverted. A boundary marker with no fluid within its support takes the
    background pressure and rho0. position_mass: the packed (x, m) records (solver.state); rho
    and density may be the same array (the fluid's is read, the boundary's written); body_force:
    f of Eq. 5 per replica [m/s^2] (solver.driving).
    """
    i = wp.tid()
    if kind[i] == FLUID:
        return
    xi = record_position(load_record(position_mass, i))
    sum_w = float(0.0)
    sum_pw = float(0.0)
    sum_rxw = wp.vec3(0.0)
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xi, image, start, seg[1], params.support, -1)
            while mask != wp.uint32(0):
                j, mask = next_candidate(start, mask)
                if kind[j] != FLUID:
                    continue
                xij = xi - record_position(load_record(position_mass, j)) + image
                w = kernel_value(pair_sqrt(wp.dot(xij, xij)), params)
                sum_w += w
                sum_pw += pressure[j] * w
                sum_rxw += xij * (rho[j] * w)
    p_w = params.background_pressure
    rho_w = params.rho0
    if sum_w > 0.0:
        p_w = (sum_pw + wp.dot(body_force[rep] - boundary_accel[i], sum_rxw)) / sum_w
        rho_w = tait_density(p_w, params)
    pressure[i] = p_w
    density[i] = rho_w
    pressure_over_rho2[i] = pressure_over_density_squared(p_w, rho_w)


@wp.kernel(cuda_max_registers=48)
def xsph_correction(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                    velocity_density: wp.array(dtype=wp.vec4), kind: wp.array(dtype=wp.int32),
                    params: SPHParams, transport_velocity: wp.array(dtype=wp.vec3)):
    """<v_a> = v_a + zeta sum_b m_b / rho_ab (v_b - v_a) W_ab (Eqs. 10-11) for each fluid marker.

    Boundary markers enter with their own (wall or body) velocity; their <v> is that velocity.
    position_mass, velocity_density: the packed (x, m) and (v, rho) records (solver.state).
    """
    i = wp.tid()
    own = load_record(velocity_density, i)
    vi = record_position(own)
    if kind[i] != FLUID:
        transport_velocity[i] = vi
        return
    xi = record_position(load_record(position_mass, i))
    rhoi = own[3]
    dv = wp.vec3(0.0)
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xi, image, start, seg[1], params.support, -1)
            while mask != wp.uint32(0):
                j, mask = next_candidate(start, mask)
                xm = load_record(position_mass, j)
                xij = xi - record_position(xm) + image
                vr = load_record(velocity_density, j)
                w = kernel_value(pair_sqrt(wp.dot(xij, xij)), params)
                dv += (record_position(vr) - vi) * pair_div(xm[3] * w, 0.5 * (rhoi + vr[3]))
    transport_velocity[i] = vi + params.xsph * dv


@wp.kernel
def shepard_density(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                    velocity_density: wp.array(dtype=wp.vec4), kind: wp.array(dtype=wp.int32), params: SPHParams,
                    rho_out: wp.array(dtype=float)):
    """Density re-initialisation, Eq. 9 normalised by Shepard: sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab.

    The sums run over fluid and boundary markers and include the marker itself. position_mass,
    velocity_density: the packed (x, m) and (v, rho) records (solver.state).
    """
    i = wp.tid()
    if kind[i] != FLUID:
        rho_out[i] = load_record(velocity_density, i)[3]
        return
    xi = record_position(load_record(position_mass, i))
    num = float(0.0)
    den = float(0.0)
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xi, image, start, seg[1], params.support, -1)
            while mask != wp.uint32(0):
                j, mask = next_candidate(start, mask)
                xm = load_record(position_mass, j)
                xij = xi - record_position(xm) + image
                mw = xm[3] * kernel_value(pair_sqrt(wp.dot(xij, xij)), params)
                num += mw
                den += pair_div(mw, load_record(velocity_density, j)[3])
    rho_out[i] = num / den


@wp.func
def no_slip_factor(depth_i: float, depth_j: float, p: SPHParams) -> float:
    """beta = min(beta_max, 1 + d_j / d_i) for a fluid marker at distance d_i from a surface and a
    boundary marker at depth d_j behind it (Morris et al. 1997)."""
    return wp.min(p.max_slip_factor, 1.0 + depth_j / wp.max(depth_i, 1.0e-6 * p.h))


@wp.func
def no_slip_difference(vij: wp.vec3, xij: wp.vec3, beta: float, omega_j: wp.vec3) -> wp.vec3:
    """v_i - v_ghost for fluid i and boundary marker j moving rigidly with angular velocity omega_j.

    The Morris extrapolation of the velocity relative to the rigid motion, w = v - v_rigid (zero on
    the surface, ghost value -(d_j / d_i) w_i), gives v_i - v_ghost = beta (v_i - v_j)
    - (beta - 1) omega_j x x_ij: exact for rigid motion plus a linear shear, and the wall formula
    beta (v_i - v_w) when omega_j = 0.
    """
    return vij * beta - wp.cross(omega_j, xij) * (beta - 1.0)


@wp.func
def pair_acceleration(xij: wp.vec3, r2: float, grad: wp.vec3, rho_i: float, p_over_rho2_i: float, vij: wp.vec3,
                      rho_j: float, p_over_rho2_j: float, mass_j: float, p: SPHParams) -> wp.vec3:
    """Acceleration of marker i by marker j: the pair term of Eq. 5 with the viscous term of Eq. 6
    (p_over_rho2: each marker's p / rho^2).

    Both sides of a fluid-boundary pair call this with the same arguments, so the force on a body
    is exactly the opposite of what its markers exert on the fluid.
    """
    rho_bar = 0.5 * (rho_i + rho_j)
    viscous = pair_div(mass_j * 2.0 * p.viscosity * wp.dot(xij, grad), rho_bar * rho_bar * (r2 + p.eps_h2))
    return vij * viscous - grad * (mass_j * (p_over_rho2_i + p_over_rho2_j))


@wp.kernel(cuda_max_registers=64)
def fluid_rates(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                velocity_density: wp.array(dtype=wp.vec4), transport_pressure: wp.array(dtype=wp.vec4),
                kind: wp.array(dtype=wp.int32),
                marker_id: wp.array(dtype=wp.int32), surface_normal: wp.array(dtype=wp.vec3),
                surface_depth: wp.array(dtype=float), boundary_omega: wp.array(dtype=wp.vec3),
                walls: WallGeometry, bodies: BodyGeometry, params: SPHParams, body_force: wp.array(dtype=wp.vec3),
                drho_dt: wp.array(dtype=float), dv_dt: wp.array(dtype=wp.vec3)):
    """Continuity (Eq. 4, with XSPH velocities) and momentum (Eqs. 5-6) for each fluid marker.

    Continuity may carry the density diffusion term of Molteni & Colagrossi (2009, Comput. Phys.
    Commun. 180, 861), delta h c_s sum_j 2 (rho_j - rho_i) V_j (x_ji . grad_i W_ij) / (r^2 +
    epsilon h^2), a Brookshaw Laplacian delta h c_s nabla^2 rho that damps the density (and so
    pressure) noise of weak compressibility. It runs over fluid pairs only, so it is antisymmetric
    and moves no volume through walls or bodies; its regularisation is Eq. 6's epsilon h^2
    (0.01 h^2 by default, as theirs). The paper has no such term: density_diffusion 0 is its scheme,
    and then the pair loop skips the term (a branch uniform across a GPU warp).

    Boundary neighbours enter the pressure term with their extrapolated pressure, and the viscous
    term with the no-slip extrapolation described in the module docstring (boundary_omega: the
    angular velocity of a BCE marker's body; walls do not rotate). position_mass,
    velocity_density, transport_pressure: the packed (x, m), (v, rho) and (<v>, p / rho^2)
    records (solver.state); body_force: f of Eq. 5 per replica [m/s^2] (solver.driving).
    """
    i = wp.tid()
    if kind[i] != FLUID:
        return
    xi = record_position(load_record(position_mass, i))
    own = load_record(velocity_density, i)
    vi = record_position(own)
    rhoi = own[3]
    own_transport = load_record(transport_pressure, i)
    ti = record_position(own_transport)
    pi_over_rho2 = own_transport[3]
    drho = float(0.0)
    diffusion = float(0.0)
    acc = wp.vec3(0.0)
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xi, image, start, seg[1], params.support, i)
            while mask != wp.uint32(0):
                j, mask = next_candidate(start, mask)
                xm = load_record(position_mass, j)
                xij = xi - record_position(xm) + image
                r2 = wp.dot(xij, xij)
                grad = kernel_gradient(xij, pair_sqrt(r2), params)
                vr = load_record(velocity_density, j)
                tp = load_record(transport_pressure, j)
                rhoj = vr[3]
                mj = xm[3]
                vij = vi - record_position(vr)
                if kind[j] == BODY:
                    body = bodies.bce_body[marker_id[j] - bodies.first_bce]
                    beta = no_slip_factor(distance_to_body(grid, bodies, body, xi), surface_depth[j], params)
                    vij = no_slip_difference(vij, xij, beta, boundary_omega[j])
                elif kind[j] == WALL:
                    depth_i = distance_to_wall(walls, xi, xij, surface_normal[j], surface_depth[j])
                    vij = vij * no_slip_factor(depth_i, surface_depth[j], params)
                volume_j = pair_div(mj, rhoj)
                drho += volume_j * wp.dot(ti - record_position(tp), grad)
                if params.density_diffusion > 0.0 and kind[j] == FLUID:
                    diffusion += volume_j * (rhoj - rhoi) * pair_div(wp.dot(xij, grad), r2 + params.eps_h2)
                acc += pair_acceleration(xij, r2, grad, rhoi, pi_over_rho2, vij, rhoj, tp[3], mj, params)
    drho_dt[i] = rhoi * drho - 2.0 * params.density_diffusion * diffusion
    dv_dt[i] = acc + body_force[rep]


@wp.func
def _moved(grid: CellGrid, x: wp.vec3, wrap: int) -> wp.vec3:
    if wrap == 1:
        return wrap_position(grid, x)
    return x


@wp.kernel
def advance_fluid(grid: CellGrid, kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                  active: wp.array(dtype=wp.int32), x0: wp.array(dtype=wp.vec3),
                  v0: wp.array(dtype=wp.vec3), rho0: wp.array(dtype=float),
                  transport_velocity: wp.array(dtype=wp.vec3), dv_dt: wp.array(dtype=wp.vec3),
                  drho_dt: wp.array(dtype=float), time_step: wp.array(dtype=float), fraction: float, wrap: int,
                  x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float)):
    """One explicit stage from the step's start state: y = y0 + dt * rate (Eq. 8 with XSPH velocities),
    dt = fraction * time_step[0] [s] (the time step on the device, so that a captured step serves
    every time step).

    Wall markers translate with their prescribed velocity (a sliding wall slides). Positions are
    wrapped into the box only if ``wrap`` is 1 (the step's last stage): at the midpoint a marker
    keeps the image of the cell it was binned in (kernels.neighbours). The markers of a replica
    that is no longer active (it failed) stay as they are.
    """
    i = wp.tid()
    if active[replica[i]] == 0:
        return
    dt = fraction * time_step[0]
    if kind[i] == WALL:
        x[i] = _moved(grid, x0[i] + v[i] * dt, wrap)
    if kind[i] != FLUID:
        return
    x[i] = _moved(grid, x0[i] + transport_velocity[i] * dt, wrap)
    v[i] = v0[i] + dv_dt[i] * dt
    rho[i] = rho0[i] + drho_dt[i] * dt


@wp.kernel
def advance_fluid_multistep(grid: CellGrid, kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                            active: wp.array(dtype=wp.int32), transport_velocity: wp.array(dtype=wp.vec3),
                            dv_dt: wp.array(dtype=wp.vec3), drho_dt: wp.array(dtype=float),
                            time_step: wp.array(dtype=float), weights: wp.array(dtype=float),
                            dv_dt_1: wp.array(dtype=wp.vec3), dv_dt_2: wp.array(dtype=wp.vec3),
                            drho_dt_1: wp.array(dtype=float), drho_dt_2: wp.array(dtype=float),
                            x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float)):
    """One Adams-Bashforth step of dt = time_step[0] [s] in place, from the rates now and of the
    two steps before (dv_dt_1, drho_dt_1 and dv_dt_2, drho_dt_2), which then move one step back.

    v and rho take y + dt (w0 f + w1 f_1 + w2 f_2), ``weights`` w on the device (the integrator
    sets them for the steps' lengths); the position takes x + dt u + dt^2 / 2 dv/dt with u the XSPH
    velocity (Eq. 10), second order without a history. Wall markers translate with their
    prescribed velocity. Positions are wrapped into the box. The markers of a replica that is no
    longer active (it failed) stay as they are.
    """
    i = wp.tid()
    if active[replica[i]] == 0:
        return
    dt = time_step[0]
    if kind[i] == WALL:
        x[i] = wrap_position(grid, x[i] + v[i] * dt)
    if kind[i] != FLUID:
        return
    a = dv_dt[i]
    a1 = dv_dt_1[i]
    d = drho_dt[i]
    d1 = drho_dt_1[i]
    x[i] = wrap_position(grid, x[i] + transport_velocity[i] * dt + a * (0.5 * dt * dt))
    v[i] = v[i] + (a * weights[0] + a1 * weights[1] + dv_dt_2[i] * weights[2]) * dt
    rho[i] = rho[i] + (d * weights[0] + d1 * weights[1] + drho_dt_2[i] * weights[2]) * dt
    dv_dt_2[i] = a1
    dv_dt_1[i] = a
    drho_dt_2[i] = d1
    drho_dt_1[i] = d


@wp.kernel
def fluid_health(kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32), x: wp.array(dtype=wp.vec3),
                 v: wp.array(dtype=wp.vec3), dv_dt: wp.array(dtype=wp.vec3), rho: wp.array(dtype=float),
                 grid: CellGrid, rho_ref: float, stats: wp.array2d(dtype=float)):
    """Reduces over each replica's fluid markers into its row of ``stats``:
    [max |v|, max |dv/dt|, max |rho/rho0 - 1|, non-finite flag, escaped flag]."""
    i = wp.tid()
    if kind[i] != FLUID:
        return
    r = replica[i]
    xi = x[i]
    vi = v[i]
    ai = dv_dt[i]
    ri = rho[i]
    finite = wp.isfinite(xi) and wp.isfinite(vi) and wp.isfinite(ai) and wp.isfinite(ri)
    if not finite:
        stats[r, 3] = 1.0
        return
    wp.atomic_max(stats, r, 0, wp.length(vi))
    wp.atomic_max(stats, r, 1, wp.length(ai))
    wp.atomic_max(stats, r, 2, wp.abs(ri / rho_ref - 1.0))
    rel = xi - grid.origin
    for k in range(3):
        if grid.periodic[k] == 0 and (rel[k] < 0.0 or rel[k] > grid.extent[k]):
            stats[r, 4] = 1.0
