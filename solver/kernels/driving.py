"""Kernels that hold a run's flow rate by adjusting the driving acceleration once per step.

Each replica's bulk velocity V_n = (sum of m v_x over its fluid markers + sum of M V_x over its
bodies) / (sum of m + sum of M), with M = rho_fluid V_b the fluid a body displaces (so V_n is the
flow rate over the cross-section, a body held in place counting as flow at rest), is reduced in
float64 at the start of step n, the markers' adds spread over slots (kernels.reduction). In a
periodic box the
pair forces between markers cancel in that sum, so over the last step V changed by
dt (F_{n-1} - D) exactly, with F_{n-1} the driving acceleration that step applied and D the drag
of the walls (and of bodies held in place) per unit mass; the step before gives D, and the
acceleration wanted over step n is

    F_n = D + (V_target - V_n) / (RELAXATION_STEPS dt_n),

which relaxes V to V_target in about RELAXATION_STEPS steps whatever D does, instead of letting
an obstructed flow slow down under a fixed body force. A step applies the weighted sum
F_n = w_0 f_n + w_1 f_{n-1} + w_2 f_{n-2} of the accelerations set for it and the two steps
before, with the weights of the step's scheme on their rates (1, 0, 0 for the midpoint rule; the
Adams-Bashforth weights otherwise, solver.integrator), so f_n = (F_n - w_1 f_{n-1} - w_2 f_{n-2}) / w_0.
Taking f_n = F_n under Adams-Bashforth weights instead makes the loop unstable (it diverged within
30 steps in cylinder_2d). The time step and the velocities live on
the device, so a captured step (solver.integrator) holds the flow rate too.
"""

from __future__ import annotations

import warp as wp

from .reduction import slot_of
from .sph import FLUID

#: Steps over which a flow-rate error relaxes (f_n above).
RELAXATION_STEPS = wp.constant(50.0)


@wp.kernel
def add_fluid_momentum(kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                       v: wp.array(dtype=wp.vec3), mass: wp.array(dtype=float),
                       partial: wp.array3d(dtype=wp.float64)):
    """Adds each fluid marker's axial momentum m v_x [kg m/s] and mass m [kg] to its slot of its
    replica's ``partial`` sums (columns 0 and 1; kernels.reduction)."""
    i = wp.tid()
    if kind[i] != FLUID:
        return
    r = replica[i]
    s = slot_of(i)
    m = wp.float64(mass[i])
    wp.atomic_add(partial, r, s, 0, m * wp.float64(v[i][0]))
    wp.atomic_add(partial, r, s, 1, m)


@wp.kernel
def add_body_momentum(body_replica: wp.array(dtype=wp.int32), volume: wp.array(dtype=float), fluid_density: float,
                      velocity: wp.array(dtype=wp.vec3), partial: wp.array3d(dtype=wp.float64)):
    """Adds each body's M V_x [kg m/s] and M [kg], M = rho_fluid V_b the mass of fluid it displaces,
    to its slot of its replica's ``partial`` sums (as add_fluid_momentum)."""
    k = wp.tid()
    r = body_replica[k]
    s = slot_of(k)
    m = wp.float64(fluid_density * volume[k])
    wp.atomic_add(partial, r, s, 0, m * wp.float64(velocity[k][0]))
    wp.atomic_add(partial, r, s, 1, m)


@wp.kernel
def update_drive(sums: wp.array2d(dtype=wp.float64), target_velocity: wp.array(dtype=wp.float64),
                 time_step: wp.array(dtype=float), weights: wp.array(dtype=float), active: wp.array(dtype=wp.int32),
                 history: wp.array2d(dtype=wp.float64), body_force: wp.array(dtype=wp.vec3)):
    """The driving acceleration f_n of each replica (module docstring) from its ``sums``.

    target_velocity: V_target [m/s]; time_step: dt_n [s]; weights: the step's weights w_0, w_1,
    w_2 on the rates of this step and the two before [1]; history: per replica
    [V_{n-1}, F_{n-1}, dt_{n-1}, 1 once a step was taken, f_{n-1}, f_{n-2}] (before the first step:
    [0, f_0, 0, 0, f_0, f_0], so D = f_0); body_force: f of Eq. 5 per replica [m/s^2], whose
    x-component is set.
    """
    r = wp.tid()
    if active[r] == 0:
        return
    bulk = sums[r, 0] / sums[r, 1]
    drag = history[r, 1]
    if history[r, 3] > wp.float64(0.0):
        drag = history[r, 1] - (bulk - history[r, 0]) / history[r, 2]
    dt = wp.float64(time_step[0])
    applied = drag + (target_velocity[r] - bulk) / (wp.float64(RELAXATION_STEPS) * dt)
    force = (applied - wp.float64(weights[1]) * history[r, 4] - wp.float64(weights[2]) * history[r, 5]) / wp.float64(weights[0])
    history[r, 0] = bulk
    history[r, 1] = applied
    history[r, 2] = dt
    history[r, 3] = wp.float64(1.0)
    history[r, 5] = history[r, 4]
    history[r, 4] = force
    f = body_force[r]
    body_force[r] = wp.vec3(float(force), f[1], f[2])


@wp.kernel
def drive_bodies(body_replica: wp.array(dtype=wp.int32), volume: wp.array(dtype=float), fluid_density: float,
                 body_force: wp.array(dtype=wp.vec3), drive_force: wp.array(dtype=wp.vec3)):
    """The driving pressure gradient's force rho_fluid V_b f on each body [N] (solver.bodies)."""
    k = wp.tid()
    drive_force[k] = body_force[body_replica[k]] * (fluid_density * volume[k])
