"""How near each fluid marker's nearest fluid neighbour is: the pairing instability's signature.

The cubic spline of Eq. 1 at h = 1.4 dx lets fluid markers clump in pairs over long runs
(Dehnen & Aly 2012, MNRAS 425, 1068, on B-spline kernels). Nothing else the solver records shows
it (the density error stays small), yet a run whose markers pair is not the continuum's flow, and
two markers on one position make the spline's gradient 0/0. One pair loop over the cell grid of
the last sort, as the rate evaluations use it (its margin covers the step since), at sample times.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

from .loads import load_record, record_position
from .neighbours import (MASK_WIDTH, CellGrid, cell_position, neighbour_mask, next_candidate, stencil_segment)
from .sph import FLUID


@wp.kernel
def nearest_fluid_spacing(grid: CellGrid, position_mass: wp.array(dtype=wp.vec4), replica: wp.array(dtype=wp.int32),
                          kind: wp.array(dtype=wp.int32), radius: float, spacing: wp.array(dtype=float)):
    """Distance of each fluid marker to its nearest other fluid marker [m], ``radius`` [m] where
    none lies within it (and for boundary markers). position_mass: the packed (x, m) records
    (solver.state); radius: at most the cells' search radius (the kernel support)."""
    i = wp.tid()
    if kind[i] != FLUID:
        spacing[i] = radius
        return
    xi = record_position(load_record(position_mass, i))
    nearest2 = radius * radius
    cp = cell_position(grid, xi)
    rep = replica[i]
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, rep, s)
        for start in range(seg[0], seg[1], MASK_WIDTH):
            mask = neighbour_mask(position_mass, xi, image, start, seg[1], radius, i)
            while mask != wp.uint32(0):
                j, mask = next_candidate(start, mask)
                if kind[j] == FLUID:
                    xij = xi - record_position(load_record(position_mass, j)) + image
                    nearest2 = wp.min(nearest2, wp.dot(xij, xij))
    spacing[i] = wp.sqrt(nearest2)
