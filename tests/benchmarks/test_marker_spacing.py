"""benchmarks/marker_spacing.py: nearest-neighbour distances of a lattice, of a paired marker and across a
periodic face, and the box a channel's run wraps in."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from marker_spacing import UNWRAPPED, main, nearest_fluid_distances, periodic_box  # noqa: E402

from solver import ChannelDomain, FluidConfig, SimulationConfig, TimeConfig  # noqa: E402


def _lattice(n, spacing):
    k = (np.arange(n) + 0.5) * spacing
    return np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)


def test_a_periodic_lattice_is_one_spacing_apart_everywhere():
    points = _lattice(6, 0.1)
    np.testing.assert_allclose(nearest_fluid_distances(points, np.full(3, 0.6)), 0.1, rtol=1e-12)


def test_a_marker_on_top_of_another_is_at_zero_and_the_rest_keep_their_spacing():
    points = _lattice(6, 0.1)
    paired = np.vstack([points, points[:1]])
    d = nearest_fluid_distances(paired, np.full(3, 0.6))
    assert d[0] == 0.0 and d[-1] == 0.0
    np.testing.assert_allclose(d[1:-1], 0.1, rtol=1e-12)


def test_neighbours_across_a_periodic_face_count_and_across_a_wall_do_not():
    points = np.array([[0.01, 0.5, 0.5], [0.99, 0.5, 0.5], [0.5, 0.01, 0.5], [0.5, 0.99, 0.5]])
    box = np.array([1.0, UNWRAPPED, 1.0])
    d = nearest_fluid_distances(points, box)
    np.testing.assert_allclose(d[:2], 0.02, rtol=1e-9)
    assert d[2] > 0.5 and d[3] > 0.5


def _channel_config():
    return SimulationConfig(domain=ChannelDomain(width=1e-3, length=1.2e-3, depth=9e-4), fluid=FluidConfig(),
                            spacing=1e-4, body_force=(0.5, 0.0, 0.0), initial_velocity="steady",
                            time=TimeConfig(end_time=1e-3, sample_interval=1e-3))


def test_a_channel_wraps_along_its_length_and_depth_only():
    np.testing.assert_allclose(periodic_box(_channel_config()), [1.2e-3, UNWRAPPED, 9e-4])


def test_the_script_reports_the_initial_lattice_at_one_spacing(tmp_path, capsys):
    path = tmp_path / "config.json"
    path.write_text(_channel_config().to_json())
    main([str(path), "--times-star", "0.0"])
    first = capsys.readouterr().out.splitlines()[0]
    assert "min 1.000" in first and "median 1.000" in first, first
