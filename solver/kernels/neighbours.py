"""Cell-list neighbour search with periodic minimum image (Warp functions and kernels only).

Markers are binned into cubic cells and sorted by cell (x fastest). With cells at least
1/``reach`` of the search radius wide, a marker's neighbours lie in the (2 reach + 1)^3 cells
around its own, visited as (2 reach + 1)^2 rows along x: the cells of a row are consecutive in the
sorted order, so a row is one contiguous index range, split in two only where it wraps across a
periodic x face. Each row is trimmed to the cells that come within the search radius of the
marker itself (rows wholly beyond it are skipped): at reach 2 that visits 270 candidates per
marker instead of 450 for 81 true neighbours on a cubic lattice with h = 1.4 dx. Periodic axes
wrap cell indices and separations (minimum image); wall-bounded axes clamp. A periodic axis must
hold at least 2 reach + 1 cells so that the stencil's cells are distinct (SimulationConfig's
3-support minimum guarantees it). Each stencil segment carries its periodic image, so the pair loops
add one vector instead of testing the minimum image per candidate (1.17x on the pair loops on an
H100 at 1e6 markers, reports/benchmarks/h100_segment_image_before_after.json). That image holds
for a candidate only while it keeps the image of the cell it was binned in: positions are
wrapped into the box when they are binned (``compute_cell_keys``) and not between two binnings,
when they may lie up to the cells' margin (CELL_MARGIN - 1 of the support) outside the box along
a periodic axis. A home cell clamped to the box then still holds every neighbour within the
support in its stencil: the cell beyond lies (reach - e) cell widths away, at least the support
for e up to reach (1 - 1 / CELL_MARGIN) cells.

Replicas (independent runs advanced together, a batch) share the grid's geometry but not its
cells: replica r's cells are the flat indices r * cells_per_replica + c, so a stencil never
reaches another replica's markers.
"""

from typing import Any

import warp as wp

from .arithmetic import pair_sqrt
from .loads import load_record, record_position

# Forward-only kernels: no adjoints are compiled (half the compile time).
wp.set_module_options({"enable_backward": False})


@wp.struct
class CellGrid:
    """The cell grid of one domain.

    origin: lower corner of the box [m]; extent: box size [m]; cell_width: per axis [m]; inv_cell:
    1 / cell_width [1/m];
    dims: cells per axis; periodic: 1 on periodic axes; reach: stencil half-width in cells;
    segments: index ranges per stencil, 2 (2 reach + 1)^2; search_radius: the distance within
    which neighbours are found [m]; cells_per_replica: dims[0] dims[1] dims[2]; cell_start: for each
    flat cell index c (over all replicas), the first sorted index of its markers, with one extra
    entry so that cell c's markers are cell_start[c] .. cell_start[c + 1] - 1 (empty cells included).
    """

    origin: wp.vec3
    extent: wp.vec3
    cell_width: wp.vec3
    inv_cell: wp.vec3
    dims: wp.vec3i
    periodic: wp.vec3i
    reach: int
    segments: int
    search_radius: float
    cells_per_replica: int
    cell_start: wp.array(dtype=wp.int32)


@wp.func
def cell_position(grid: CellGrid, x: wp.vec3) -> wp.vec3:
    """Position x in cell units from the grid's origin (cell k spans [k, k + 1) on each axis)."""
    return wp.cw_mul(x - grid.origin, grid.inv_cell)


@wp.func
def _home_cell(s: wp.vec3, grid: CellGrid) -> wp.vec3i:
    return wp.vec3i(
        wp.clamp(int(wp.floor(s[0])), 0, grid.dims[0] - 1),
        wp.clamp(int(wp.floor(s[1])), 0, grid.dims[1] - 1),
        wp.clamp(int(wp.floor(s[2])), 0, grid.dims[2] - 1),
    )


@wp.func
def cell_of(grid: CellGrid, x: wp.vec3) -> wp.vec3i:
    """Cell coordinates of position x, clamped into the grid."""
    return _home_cell(cell_position(grid, x), grid)


@wp.func
def _wrap_cell(c: int, n: int, periodic: int) -> int:
    """Cell index c (-n <= c < 2n) along an axis of n cells: wrapped if periodic, -1 if outside a
    bounded axis. A stencil reaches at most reach < n cells beyond the box (CellList)."""
    if c >= 0 and c < n:
        return c
    if periodic == 0:
        return -1
    if c < 0:
        return c + n
    return c - n


@wp.func
def _gap(offset: int, s: float, home: int, width: float) -> float:
    """Distance along an axis from a point at cell coordinate s (home cell ``home``) to the cell
    ``offset`` cells away [m]; zero for the home cell."""
    if offset > 0:
        return wp.max(float(home + offset) - s, 0.0) * width
    if offset < 0:
        return wp.max(s - float(home + offset + 1), 0.0) * width
    return 0.0


@wp.func
def _image(offset_cell: int, n: int, length: float) -> float:
    """What to add along an axis to x_own - x_candidate for a candidate whose cell lies at the
    unwrapped index ``offset_cell`` of an axis of n cells wrapped at ``length`` [m]: +length
    below the box, -length above it, 0 inside."""
    if offset_cell < 0:
        return length
    if offset_cell >= n:
        return -length
    return 0.0


@wp.func
def stencil_segment(grid: CellGrid, s: wp.vec3, replica: int, k: int):
    """Sorted index range [begin, end) of piece k % 2 of row k // 2 of the stencil of the marker at
    cell coordinates s (``cell_position``) in ``replica``, and the segment's periodic image: the
    vector to add to x_own - x_candidate for each of its candidates [m].

    Row k covers the cells (c.x - reach .. c.x + reach, c.y + dy, c.z + dz) around the home cell
    c, trimmed to those within the search radius of the marker; it is empty if no cell is, or if
    its y or z lies outside a bounded axis. Its second piece is empty unless it wraps across x.
    All cells of a piece lie on the same side of every periodic face, so one image serves the
    piece: the minimum-image separation (``separation``) once per segment instead of per pair,
    equal to it to the bit for every candidate within the search radius while positions lie in
    the box, and the same pair's separation between binnings, when a marker keeps the image of
    its cell (module docstring). On a GPU the row's half-length takes the approximate square root
    (kernels.arithmetic): its 2^-23 relative error is far inside the cells' margin over the support.
    """
    c = _home_cell(s, grid)
    width = 2 * grid.reach + 1
    row = k // 2
    piece = k % 2
    dy = row % width - grid.reach
    dz = row // width - grid.reach
    empty = wp.vec2i(0, 0)
    image = wp.vec3(0.0)
    if piece == 1 and (grid.periodic[0] == 0 or (c[0] >= grid.reach and c[0] + grid.reach < grid.dims[0])):
        return empty, image  # the row cannot wrap across x: half the calls end here
    gy = _gap(dy, s[1], c[1], grid.cell_width[1])
    gz = _gap(dz, s[2], c[2], grid.cell_width[2])
    room = grid.search_radius * grid.search_radius - gy * gy - gz * gz
    if room < 0.0:
        return empty, image
    cy = _wrap_cell(c[1] + dy, grid.dims[1], grid.periodic[1])
    cz = _wrap_cell(c[2] + dz, grid.dims[2], grid.periodic[2])
    if cy < 0 or cz < 0:
        return empty, image
    image[1] = _image(c[1] + dy, grid.dims[1], grid.extent[1])
    image[2] = _image(c[2] + dz, grid.dims[2], grid.extent[2])
    half = pair_sqrt(room) * grid.inv_cell[0]
    nx = grid.dims[0]
    lo = wp.max(int(wp.floor(s[0] - half)), c[0] - grid.reach)
    hi = wp.min(int(wp.floor(s[0] + half)), c[0] + grid.reach)
    if grid.periodic[0] == 1 and lo < 0:
        if piece == 0:
            lo = lo + nx
            hi = nx - 1
            image[0] = grid.extent[0]
        else:
            lo = 0
    elif grid.periodic[0] == 1 and hi >= nx:
        if piece == 0:
            hi = nx - 1
        else:
            lo = 0
            hi = hi - nx
            image[0] = -grid.extent[0]
    elif piece == 1:
        return empty, image
    else:
        lo = wp.max(lo, 0)
        hi = wp.min(hi, nx - 1)
    if hi < lo:
        return empty, image
    base = replica * grid.cells_per_replica + (cz * grid.dims[1] + cy) * nx
    return wp.vec2i(grid.cell_start[base + lo], grid.cell_start[base + hi + 1]), image


#: Candidates a neighbour mask covers: the bits of a uint32.
MASK_WIDTH = wp.constant(32)

_LOWEST_BIT_SNIPPET = """
#if defined(__CUDA_ARCH__)
    return __ffs(mask) - 1;
#else
    return __builtin_ctz(mask);
#endif
"""


@wp.func_native(_LOWEST_BIT_SNIPPET)
def lowest_bit(mask: wp.uint32) -> int:
    """Index of the lowest set bit of a non-zero mask."""
    ...


@wp.func
def next_candidate(start: int, mask: wp.uint32):
    """The candidate index start + (lowest set bit of a non-zero ``mask``), and the mask without
    that bit: one step of a pair loop over a ``neighbour_mask``, in increasing candidate order."""
    return start + lowest_bit(mask), mask & (mask - wp.uint32(1))


@wp.func
def neighbour_mask(positions: wp.array(dtype=wp.vec4), xi: wp.vec3, image: wp.vec3, start: int, stop: int,
                   radius: float, own: int) -> wp.uint32:
    """Bit k set for each candidate j = start + k (k < MASK_WIDTH, j < stop) other than ``own``
    with |xi - x_j + image| < radius [m]; positions: packed records, x in the first three floats.

    A pair loop tests a stencil segment's candidates into a mask first, then evaluates the set
    bits in order (``next_candidate``): the lanes of a GPU warp then run the costly pair body once
    per neighbour of the lane with most of them, rather than once per candidate of the lane with
    most of those, while each lane's sum keeps the order of the candidates.
    """
    mask = wp.uint32(0)
    for j in range(start, wp.min(stop, start + MASK_WIDTH)):
        xij = xi - record_position(load_record(positions, j)) + image
        if wp.dot(xij, xij) < radius * radius and j != own:
            mask = mask | (wp.uint32(1) << wp.uint32(j - start))
    return mask


@wp.func
def _min_image(d: float, length: float, periodic: int) -> float:
    """Nearest periodic image of a separation d with |d| < 1.5 length (positions lie in the box,
    or beyond it by at most the cells' margin between two binnings)."""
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


@wp.func
def nearest_image(grid: CellGrid, x: wp.vec3, reference: wp.vec3) -> wp.vec3:
    """x moved by whole periods along the periodic axes to the image nearest ``reference`` [m]."""
    out = x
    for k in range(3):
        if grid.periodic[k] == 1:
            out[k] = x[k] + grid.extent[k] * wp.round((reference[k] - x[k]) / grid.extent[k])
    return out


@wp.kernel
def compute_cell_keys(grid: CellGrid, x: wp.array(dtype=wp.vec3), replica: wp.array(dtype=wp.int32),
                      keys: wp.array(dtype=wp.int32), order: wp.array(dtype=wp.int32)):
    """Wraps each position into the box, then its flat cell index (its replica's cells), and the
    identity permutation to be sorted along with it.

    Between two sorts a marker keeps the image of the cell it was binned in (positions are not
    wrapped at the midpoint stage, BCE markers are placed at the image nearest their last place),
    which ``stencil_segment``'s per-segment image needs; the sort is where positions are wrapped.
    """
    i = wp.tid()
    xi = wrap_position(grid, x[i])
    x[i] = xi
    c = cell_of(grid, xi)
    keys[i] = replica[i] * grid.cells_per_replica + (c[2] * grid.dims[1] + c[1]) * grid.dims[0] + c[0]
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
