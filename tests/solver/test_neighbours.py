"""The cell list finds exactly the brute-force neighbour sets, across periodic faces, at negative
coordinates and within each replica of a batch; the trimmed stencil visits fewer candidates; a
segment's periodic image gives the per-pair minimum-image separation to the bit; a neighbour mask
holds exactly the candidates within the radius, and its bits come out in candidate order."""

import numpy as np
import pytest
import warp as wp

from solver.kernels.neighbours import (MASK_WIDTH, CellGrid, cell_position, neighbour_mask, next_candidate, separation,
                                      stencil_segment)
from solver.neighbours import CellList

MAX_NEIGHBOURS = 256


@wp.kernel
def _neighbour_lists(grid: CellGrid, x: wp.array(dtype=wp.vec3), replica: wp.array(dtype=wp.int32), radius: float,
                     ids: wp.array(dtype=wp.int32), lists: wp.array2d(dtype=wp.int32), counts: wp.array(dtype=wp.int32),
                     candidates: wp.array(dtype=wp.int32)):
    i = wp.tid()
    cp = cell_position(grid, x[i])
    n = int(0)
    visited = int(0)
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, replica[i], s)
        visited += seg[1] - seg[0]
        for j in range(seg[0], seg[1]):
            if j != i and wp.length(x[i] - x[j] + image) < radius:
                if n < MAX_NEIGHBOURS:
                    lists[i, n] = ids[j]
                n += 1
    counts[i] = n
    candidates[i] = visited


@wp.kernel
def _image_mismatch(grid: CellGrid, x: wp.array(dtype=wp.vec3), replica: wp.array(dtype=wp.int32), radius: float,
                    mismatches: wp.array(dtype=wp.int32), wrapped: wp.array(dtype=wp.int32)):
    i = wp.tid()
    cp = cell_position(grid, x[i])
    for s in range(grid.segments):
        seg, image = stencil_segment(grid, cp, replica[i], s)
        for j in range(seg[0], seg[1]):
            reference = separation(grid, x[i], x[j])
            if wp.length(reference) >= radius:
                continue
            if wp.length(image) > 0.0:
                wrapped[i] = wrapped[i] + 1
            d = x[i] - x[j] + image
            if d[0] != reference[0] or d[1] != reference[1] or d[2] != reference[2]:
                mismatches[i] = mismatches[i] + 1


def _search(points, replica, origin, extent, periodic, radius, reach, device):
    """Neighbour lists (indices into points), neighbour counts and candidates visited, per point."""
    n = len(points)
    cells = CellList(origin, extent, periodic, radius, n, device, reach=reach, replicas=int(replica.max()) + 1)
    x = wp.array(points.astype(np.float32), dtype=wp.vec3, device=device)
    order = cells.build(x, wp.array(replica, dtype=wp.int32, device=device)).numpy()
    xs = wp.array(points[order].astype(np.float32), dtype=wp.vec3, device=device)
    lists = wp.full((n, MAX_NEIGHBOURS), -1, dtype=wp.int32, device=device)
    counts = wp.zeros(n, dtype=wp.int32, device=device)
    candidates = wp.zeros(n, dtype=wp.int32, device=device)
    wp.launch(_neighbour_lists, dim=n, device=device, inputs=[
        cells.grid, xs, wp.array(replica[order], dtype=wp.int32, device=device), radius,
        wp.array(order, dtype=wp.int32, device=device), lists, counts, candidates])
    return order, lists.numpy(), counts.numpy(), candidates.numpy()


def _brute_force(points, replica, extent, periodic, radius):
    d = points[:, None, :] - points[None, :, :]
    for k in range(3):
        if periodic[k]:
            d[..., k] -= extent[k] * np.round(d[..., k] / extent[k])
    dist = np.linalg.norm(d, axis=2)
    np.fill_diagonal(dist, np.inf)
    dist[replica[:, None] != replica[None, :]] = np.inf
    return [set(np.nonzero(row < radius)[0]) for row in dist]


@pytest.mark.parametrize("replicas", [1, 3])
@pytest.mark.parametrize("reach", [1, 2])
@pytest.mark.parametrize("periodic", [(True, False, False), (True, False, True), (True, True, True)])
def test_neighbour_sets_match_brute_force(periodic, reach, replicas, device):
    rng = np.random.default_rng(7)
    radius = 0.3
    origin = np.array([-1.3, -0.9, -2.0])       # negative coordinates on every axis
    extent = np.array([1.0, 1.8, 1.05])          # 3 cells at the periodic minimum along x
    n = 900
    points = origin + rng.uniform(0, 1, (n, 3)) * extent
    points[:60, 0] = origin[0] + rng.choice([1e-6, extent[0] - 1e-6], 60)   # hugging the periodic faces
    points[60:120, 2] = origin[2] + rng.choice([1e-6, extent[2] - 1e-6], 60)
    replica = rng.integers(0, replicas, n).astype(np.int32)
    order, lists, counts, _ = _search(points, replica, origin, extent, periodic, radius, reach, device)
    expected = _brute_force(points.astype(np.float32).astype(np.float64), replica, extent, periodic, radius)
    assert counts.max() < MAX_NEIGHBOURS
    crossing = 0
    for k, i in enumerate(order):
        found = set(lists[k, : counts[k]])
        assert len(found) == counts[k], "a neighbour was visited twice"
        assert found == expected[i], f"marker {i}: cell list and brute force differ"
        crossing += any(abs(points[i, 0] - points[j, 0]) > radius for j in found)
    assert crossing > 0, "the test must exercise pairs across the periodic x faces"


def test_trimmed_stencil_visits_fewer_candidates(device):
    """On a cubic lattice with the solver's search radius (1.05 x 2.8 dx) and reach 2, the rows
    trimmed to the search sphere visit about 270 candidates per marker for 92 neighbours; the
    whole 5 x 5 x 5 cell block would hold about 450."""
    dx, n = 1.0, 16
    axis = (np.arange(n) + 0.5) * dx
    points = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    radius = 1.05 * 2.8 * dx
    _, _, counts, candidates = _search(points, np.zeros(len(points), dtype=np.int32), np.zeros(3),
                                       np.full(3, n * dx), (True, True, True), radius, 2, device)
    assert np.mean(counts) == 92       # lattice sites within 2.94 dx, the marker itself left out
    assert 240 < np.mean(candidates) < 300


@pytest.mark.parametrize("reach, dims", [(1, (3, 3, 6)), (2, (6, 6, 13))])
def test_cells_are_at_least_radius_over_reach_wide(reach, dims, device):
    cells = CellList(np.zeros(3), np.array([1.0, 0.95, 2.0]), (True, False, True), 0.3, 10, device, reach=reach)
    assert cells.dims == dims
    assert np.all(cells.cell_width >= 0.3 / reach)


@pytest.mark.parametrize("reach", [1, 2, 3])
def test_segment_image_equals_minimum_image_to_the_bit(reach, device):
    """Every neighbour within the radius, across all three periodic faces (positions in float32,
    some within 1e-6 of a face), gets the same separation from its segment's image as from the
    per-pair minimum image."""
    rng = np.random.default_rng(11)
    radius = 0.3
    origin = np.array([-1.3, -0.9, -2.0])
    extent = np.array([1.0, 1.1, 1.05])
    points = origin + rng.uniform(0, 1, (1200, 3)) * extent
    for k in range(3):
        points[100 * k: 100 * (k + 1), k] = origin[k] + rng.choice([1e-6, extent[k] - 1e-6], 100)
    n = len(points)
    cells = CellList(origin, extent, (True, True, True), radius, n, device, reach=reach)
    replica = wp.zeros(n, dtype=wp.int32, device=device)
    order = cells.build(wp.array(points.astype(np.float32), dtype=wp.vec3, device=device), replica).numpy()
    xs = wp.array(points[order].astype(np.float32), dtype=wp.vec3, device=device)
    mismatches = wp.zeros(n, dtype=wp.int32, device=device)
    wrapped = wp.zeros(n, dtype=wp.int32, device=device)
    wp.launch(_image_mismatch, dim=n, device=device, inputs=[cells.grid, xs, replica, radius, mismatches, wrapped])
    assert wrapped.numpy().sum() > 1000, "the test must exercise pairs across the periodic faces"
    assert mismatches.numpy().sum() == 0


@wp.kernel
def _masked_candidates(positions: wp.array(dtype=wp.vec4), image: wp.vec3, stop: int, radius: float, own: int,
                       found: wp.array(dtype=wp.int32), count: wp.array(dtype=wp.int32)):
    """Marker 0's candidates 0 .. stop - 1 within radius, as the pair loops visit them: mask by mask."""
    xi = wp.vec3(positions[0][0], positions[0][1], positions[0][2])
    n = int(0)
    for start in range(0, stop, MASK_WIDTH):
        mask = neighbour_mask(positions, xi, image, start, stop, radius, own)
        while mask != wp.uint32(0):
            j, mask = next_candidate(start, mask)
            found[n] = j
            n += 1
    count[0] = n


@pytest.mark.parametrize("stop, own", [(5, 0), (32, -1), (33, 0), (100, 7)])
def test_neighbour_mask_holds_the_candidates_within_the_radius_in_order(stop, own, device):
    """Segments shorter than, equal to and longer than one mask (MASK_WIDTH = 32, so the last bit,
    the sign bit of an int32, is set too); the marker named ``own`` is left out, every other
    candidate within the radius of x_0 + image comes out once, in increasing order."""
    rng = np.random.default_rng(stop)
    x = rng.uniform(-1.0, 1.0, (100, 3)).astype(np.float32)
    x[31] = x[0]  # bit 31 of the first mask is set
    image = np.array([0.25, 0.0, -0.5], dtype=np.float32)
    records = np.column_stack([x, np.ones(100)]).astype(np.float32)
    found = wp.zeros(100, dtype=wp.int32, device=device)
    count = wp.zeros(1, dtype=wp.int32, device=device)
    wp.launch(_masked_candidates, dim=1, device=device,
              inputs=[wp.array(records, dtype=wp.vec4, device=device), wp.vec3(*image), stop, 0.9, own, found, count])
    d = x[0] - x[:stop] + image
    expected = [j for j in range(stop) if j != own and float(np.dot(d[j], d[j])) < np.float32(0.9) ** 2]
    assert 31 in expected or stop <= 31
    assert found.numpy()[:count.numpy()[0]].tolist() == expected
