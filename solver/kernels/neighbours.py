"""Cell-list neighbour search with periodic minimum image (Warp functions and kernels only).

Markers are binned into cubic cells at least one kernel support wide, sorted by cell, and each
marker visits the 27 cells around its own. Periodic axes wrap cell indices and separations
(minimum image); wall-bounded axes clamp. A periodic axis must hold at least 3 cells so that the
27 stencil cells are distinct (SimulationConfig checks this).
"""

from typing import Any

import warp as wp

# Forward-only kernels: no adjoints are compiled (half the compile time).
wp.set_module_options({"enable_backward": False})


@wp.struct
class CellGrid:
    """The cell grid of one domain.

    origin: lower corner of the box [m]; extent: box size [m]; inv_cell: 1 / cell width [1/m];
    dims: cells per axis; periodic: 1 on periodic axes; cell_start, cell_end: index range of each
    cell's markers in the sorted arrays (start == end for an empty cell).
    """

    origin: wp.vec3
    extent: wp.vec3
    inv_cell: wp.vec3
    dims: wp.vec3i
    periodic: wp.vec3i
    cell_start: wp.array(dtype=wp.int32)
    cell_end: wp.array(dtype=wp.int32)


@wp.func
def cell_of(grid: CellGrid, x: wp.vec3) -> wp.vec3i:
    """Cell coordinates of position x, clamped into the grid."""
    s = wp.cw_mul(x - grid.origin, grid.inv_cell)
    return wp.vec3i(
        wp.clamp(int(wp.floor(s[0])), 0, grid.dims[0] - 1),
        wp.clamp(int(wp.floor(s[1])), 0, grid.dims[1] - 1),
        wp.clamp(int(wp.floor(s[2])), 0, grid.dims[2] - 1),
    )


@wp.func
def _wrap_cell(c: int, n: int, periodic: int) -> int:
    """Cell index c along an axis of n cells: wrapped if periodic, -1 if outside a bounded axis."""
    if c >= 0 and c < n:
        return c
    if periodic == 0:
        return -1
    return (c + n) % n


@wp.func
def stencil_cell(grid: CellGrid, c: wp.vec3i, k: int) -> int:
    """Flat index of the k-th (0..26) cell of the 3x3x3 stencil around cell c; -1 if it does not exist."""
    cx = _wrap_cell(c[0] + k % 3 - 1, grid.dims[0], grid.periodic[0])
    cy = _wrap_cell(c[1] + (k // 3) % 3 - 1, grid.dims[1], grid.periodic[1])
    cz = _wrap_cell(c[2] + k // 9 - 1, grid.dims[2], grid.periodic[2])
    if cx < 0 or cy < 0 or cz < 0:
        return -1
    return (cz * grid.dims[1] + cy) * grid.dims[0] + cx


@wp.func
def _min_image(d: float, length: float, periodic: int) -> float:
    if periodic == 0:
        return d
    return d - length * wp.round(d / length)


@wp.func
def separation(grid: CellGrid, xa: wp.vec3, xb: wp.vec3) -> wp.vec3:
    """x_a - x_b under the minimum-image convention of the periodic axes [m]."""
    d = xa - xb
    return wp.vec3(
        _min_image(d[0], grid.extent[0], grid.periodic[0]),
        _min_image(d[1], grid.extent[1], grid.periodic[1]),
        _min_image(d[2], grid.extent[2], grid.periodic[2]),
    )


@wp.func
def wrap_position(grid: CellGrid, x: wp.vec3) -> wp.vec3:
    """x moved into the box along the periodic axes [m]."""
    r = x - grid.origin
    for k in range(3):
        if grid.periodic[k] == 1:
            r[k] = r[k] - grid.extent[k] * wp.floor(r[k] / grid.extent[k])
    return r + grid.origin


@wp.kernel
def compute_cell_keys(grid: CellGrid, x: wp.array(dtype=wp.vec3), keys: wp.array(dtype=wp.int32),
                      order: wp.array(dtype=wp.int32)):
    """Flat cell index of each marker, and the identity permutation to be sorted along with it."""
    i = wp.tid()
    c = cell_of(grid, x[i])
    keys[i] = (c[2] * grid.dims[1] + c[1]) * grid.dims[0] + c[0]
    order[i] = i


@wp.kernel
def find_cell_ranges(keys: wp.array(dtype=wp.int32), count: int, cell_start: wp.array(dtype=wp.int32),
                     cell_end: wp.array(dtype=wp.int32)):
    """Start and end of each cell's run of markers in the sorted key array (cells zeroed before)."""
    i = wp.tid()
    key = keys[i]
    if i == 0 or keys[i - 1] != key:
        cell_start[key] = i
    if i == count - 1 or keys[i + 1] != key:
        cell_end[key] = i + 1


@wp.kernel
def gather(src: wp.array(dtype=Any), order: wp.array(dtype=wp.int32), dst: wp.array(dtype=Any)):
    """dst[i] = src[order[i]]: applies the sort permutation to one marker attribute."""
    i = wp.tid()
    dst[i] = src[order[i]]
