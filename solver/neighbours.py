"""CellList: bins markers into cells, sorts them by cell and records each cell's range.

The sort permutation is returned so that the caller reorders every marker attribute with it;
cell-sorted data keeps the neighbours of a marker close in memory (coalesced on a GPU).
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from .kernels import neighbours as nk


#: Cells per search radius by default. 1 is the classic 27-cell stencil; 2 (cells half a support
#: wide, 125 of them) visits 42% fewer candidates and measured 20% faster per step on one CPU core.
DEFAULT_REACH = 2


class CellList:
    """Cell grid over an axis-aligned box for neighbours within ``search_radius``.

    origin, extent: the box [m]; periodic: per axis; search_radius: usually the kernel support
    times a small margin [m]; capacity: number of markers; device: a Warp device; reach: cells per
    search radius (cells at least search_radius / reach wide, (2 reach + 1)^3 of them visited);
    replicas: independent runs sharing the box, each with cells of its own.
    """

    def __init__(self, origin, extent, periodic, search_radius: float, capacity: int, device,
                 reach: int = DEFAULT_REACH, replicas: int = 1):
        extent = np.asarray(extent, dtype=float)
        dims = np.maximum(np.floor(extent * reach / search_radius).astype(int), 1)
        per_replica = math.prod(int(d) for d in dims)
        if per_replica * replicas >= 2**31:
            raise ValueError(f"the neighbour grid would have {per_replica * replicas} cells ({replicas} replicas), "
                             f"more than an int32 indexes")
        self.dims = tuple(int(d) for d in dims)
        self.cell_width = extent / dims
        self.capacity = capacity
        self.device = device
        n_cells = per_replica * replicas
        grid = nk.CellGrid()
        grid.origin = wp.vec3(*np.asarray(origin, dtype=float))
        grid.extent = wp.vec3(*extent)
        grid.cell_width = wp.vec3(*self.cell_width)
        grid.inv_cell = wp.vec3(*(1.0 / self.cell_width))
        grid.dims = wp.vec3i(*self.dims)
        grid.periodic = wp.vec3i(*(int(p) for p in periodic))
        grid.reach = reach
        grid.segments = 2 * (2 * reach + 1) ** 2
        grid.search_radius = float(search_radius)
        grid.cells_per_replica = per_replica
        grid.cell_start = wp.zeros(n_cells + 1, dtype=wp.int32, device=device)
        self.grid = grid
        self._counts = wp.zeros(n_cells + 1, dtype=wp.int32, device=device)
        self._keys = wp.zeros(2 * capacity, dtype=wp.int32, device=device)
        self._order = wp.zeros(2 * capacity, dtype=wp.int32, device=device)
        self._key_bits = max(1, int(n_cells - 1).bit_length())

    def build(self, x: wp.array, replica: wp.array) -> wp.array:
        """Bins positions ``x`` of markers of replicas ``replica``; returns the permutation that
        sorts markers by cell.

        After the caller applies it to the marker arrays, ``grid`` indexes the sorted order.
        """
        n = self.capacity
        wp.launch(nk.compute_cell_keys, dim=n, inputs=[self.grid, x, replica, self._keys, self._order],
                  device=self.device)
        wp.utils.radix_sort_pairs(self._keys, self._order, n, end_bit=self._key_bits)
        self._counts.zero_()
        wp.launch(nk.count_cells, dim=n, inputs=[self._keys, self._counts], device=self.device)
        wp.utils.array_scan(self._counts, self.grid.cell_start, inclusive=False)
        return self._order[:n]
