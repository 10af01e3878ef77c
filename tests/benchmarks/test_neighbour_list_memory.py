"""benchmarks/neighbour_list_memory.py: neighbour counts of a lattice against counting by hand, and the
list's bytes per marker."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from neighbour_list_memory import list_memory, neighbour_counts  # noqa: E402


def _lattice(n):
    return np.stack(np.meshgrid(*(np.arange(n, dtype=float),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)


def _lattice_points_within(radius):
    k = np.arange(-int(radius) - 1, int(radius) + 2)
    offsets = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
    return int((np.linalg.norm(offsets, axis=1) <= radius).sum()) - 1


def test_every_marker_of_a_periodic_lattice_has_the_lattice_count():
    points = _lattice(8)
    counts = neighbour_counts(points, np.zeros(3), np.full(3, 8.0), np.array([True] * 3), 2.8, np.arange(len(points)))
    # |n|^2 <= 7.84 on the integer lattice: 1 + 6 + 12 + 8 + 6 + 24 + 24 points (|n|^2 = 0 ... 6), less itself
    assert _lattice_points_within(2.8) == 80
    assert np.all(counts == 80)


def test_a_corner_of_an_open_box_sees_one_octant():
    points = _lattice(8)
    corner = np.flatnonzero(np.all(points == 0, axis=1))
    (count,) = neighbour_counts(points, np.zeros(3), np.full(3, 8.0), np.array([False] * 3), 2.8, corner)
    k = np.arange(4)
    octant = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
    assert count == int((np.linalg.norm(octant, axis=1) <= 2.8).sum()) - 1


def test_list_bytes_grow_with_the_skin_and_count_four_bytes_a_neighbour():
    from solver import BoxDomain, FluidConfig, SimulationConfig, TimeConfig

    dx = 1e-4
    config = SimulationConfig(domain=BoxDomain(size=(10 * dx,) * 3), spacing=dx,
                              fluid=FluidConfig(reference_velocity=1e-3), time=TimeConfig(end_time=1.0, sample_interval=1.0))
    result = list_memory(config, [0.0, 0.1], sample_size=200)
    bare, skinned = result["skins"]
    within = _lattice_points_within(config.kernel_support / dx)
    assert bare["neighbours_mean"] == bare["neighbours_max"] == within
    assert bare["row_list_bytes_per_marker"] == 4 * within
    assert bare["compact_list_bytes_per_marker"] == 4 * (within + 1)
    assert skinned["neighbours_mean"] > bare["neighbours_mean"]
