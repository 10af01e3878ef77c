"""Cell-list neighbour search with periodic minimum image (Warp functions and kernels only).

Markers are binned into cubic cells and sorted by cell (x fastest). With cells at least
1/``reach`` of the kernel support wide, a marker's neighbours lie in the (2 reach + 1)^3 cells
around its own, visited as (2 reach + 1)^2 rows along x: the cells of a row are consecutive in the
sorted order, so a row is one contiguous index range, split in two only where it wraps across a
periodic x face. Periodic axes wrap cell indices and separations (minimum image); wall-bounded
axes clamp. A periodic axis must hold at least 2 reach + 1 cells so that the stencil's cells are
distinct (SimulationConfig's 3-support minimum guarantees it).
"""

from typing import Any

import warp as wp

# Forward-only kernels: no adjoints are compiled (half the compile time).
wp.set_module_options({"enable_backward": False})


@wp.struct
class CellGrid:
    """The cell grid of one domain.

    origin: lower corner of the box [m]; extent: box size [m]; inv_cell: 1 / cell width [1/m];
    dims: cells per axis; periodic: 1 on periodic axes; reach: stencil half-width in cells;
    segments: index ranges per stencil, 2 (2 reach + 1)^2; cell_start: for each flat cell index c,
    the first sorted index of its markers, with one extra entry so that cell c's markers are
    cell_start[c] .. cell_start[c + 1] - 1 (empty cells included).
    """

    origin: wp.vec3
    extent: wp.vec3
    inv_cell: wp.vec3
    dims: wp.vec3i
    periodic: wp.vec3i
    reach: int
    segments: int
    cell_start: wp.array(dtype=wp.int32)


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
def stencil_segment(grid: CellGrid, c: wp.vec3i, s: int) -> wp.vec2i:
    """Sorted index range [begin, end) of piece s % 2 of row s // 2 of the stencil around cell c.

    Row k covers the cells (c.x - reach .. c.x + reach, c.y + dy, c.z + dz); it is empty if that
    y or z lies outside a bounded axis, and its second piece is empty unless it wraps across x.
    """
    width = 2 * grid.reach + 1
    row = s // 2
    piece = s % 2
    cy = _wrap_cell(c[1] + row % width - grid.reach, grid.dims[1], grid.periodic[1])
    cz = _wrap_cell(c[2] + row // width - grid.reach, grid.dims[2], grid.periodic[2])
    if cy < 0 or cz < 0:
        return wp.vec2i(0, 0)
    nx = grid.dims[0]
    lo = c[0] - grid.reach
    hi = c[0] + grid.reach
    if grid.periodic[0] == 1 and lo < 0:
        if piece == 0:
            lo = lo + nx
            hi = nx - 1
        else:
            lo = 0
    elif grid.periodic[0] == 1 and hi >= nx:
        if piece == 0:
            hi = nx - 1
        else:
            lo = 0
            hi = hi - nx
    elif piece == 1:
        return wp.vec2i(0, 0)
    else:
        lo = wp.max(lo, 0)
        hi = wp.min(hi, nx - 1)
    base = (cz * grid.dims[1] + cy) * nx
    return wp.vec2i(grid.cell_start[base + lo], grid.cell_start[base + hi + 1])


@wp.func
def _min_image(d: float, length: float, periodic: int) -> float:
    """Nearest periodic image of a separation d with |d| < length (positions lie in the box)."""
    if periodic == 1:
        if d > 0.5 * length:
            return d - length
        if d < -0.5 * length:
            return d + length
    return d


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
def count_cells(keys: wp.array(dtype=wp.int32), counts: wp.array(dtype=wp.int32)):
    """Markers per cell (counts zeroed before); an exclusive scan of it gives cell_start."""
    wp.atomic_add(counts, keys[wp.tid()], 1)


@wp.kernel
def gather(src: wp.array(dtype=Any), order: wp.array(dtype=wp.int32), dst: wp.array(dtype=Any)):
    """dst[i] = src[order[i]]: applies the sort permutation to one marker attribute."""
    i = wp.tid()
    dst[i] = src[order[i]]
