"""Kernels that hold each replica's fluid volume at its initial value (FluidConfig.conserve_volume).

The fluid of a closed periodic box keeps its volume V_0 (the bodies' volumes are fixed), so its
SPH volume sum_i m_i / rho_i should stay V_0. The density of Eqs. 4 and 9 does not keep it: its
error drifts, and the mean pressure with it, by c_s^2 rho_0 times the relative drift. After a
density re-initialisation each replica's sum V is reduced in float64 (the markers' adds spread
over slots, kernels.reduction) and every fluid density of
the replica is multiplied by V / V_0, which makes the sum V_0 again. The factor differs from 1
by the drift since the last re-initialisation (steps apart), so the density's variations, and
the pressure gradients, stay as they were but for that factor.
"""

from __future__ import annotations

import warp as wp

from .reduction import slot_of
from .sph import FLUID


@wp.kernel
def add_fluid_volume(kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                     mass: wp.array(dtype=float), rho: wp.array(dtype=float),
                     partial: wp.array3d(dtype=wp.float64)):
    """Adds each fluid marker's SPH volume m / rho [m^3] to its slot of its replica's ``partial``
    sums (column 0; kernels.reduction)."""
    i = wp.tid()
    if kind[i] != FLUID:
        return
    wp.atomic_add(partial, replica[i], slot_of(i), 0, wp.float64(mass[i]) / wp.float64(rho[i]))


@wp.kernel
def restore_fluid_volume(kind: wp.array(dtype=wp.int32), replica: wp.array(dtype=wp.int32),
                         active: wp.array(dtype=wp.int32), volume: wp.array2d(dtype=wp.float64),
                         target: wp.array(dtype=wp.float64), rho: wp.array(dtype=float)):
    """rho <- rho V / V_0 for the fluid of every running replica, so that its sum m / rho is V_0
    [m^3]; ``volume`` holds V in column 0."""
    i = wp.tid()
    if kind[i] != FLUID:
        return
    r = replica[i]
    if active[r] == 0:
        return
    rho[i] = rho[i] * float(volume[r, 0] / target[r])
