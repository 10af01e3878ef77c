"""Placement: gaps from walls and other bodies, uniform per area, random orientations, counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ensemble.expand import expand
from ensemble.placement import PlacementError, place_bodies, placement_rng, random_quaternion
from ensemble.schema import load_campaign
from solver import BodyConfig, ChannelDomain, PipeDomain, SimulationConfig, TimeConfig, shapes

PIPE = SimulationConfig(domain=PipeDomain(radius=1e-3, length=4e-3), spacing=1e-4, body_force=(1e-2, 0, 0),
                        time=TimeConfig(end_time=1.0, sample_interval=1.0))
SPHERE = BodyConfig.sphere(2e-4, (0.0, 0.0, 0.0))


def min_image_distances(config, bodies):
    x = np.array([b.position for b in bodies])
    sep = x[:, None, :] - x[None, :, :]
    sep[..., 0] -= config.domain.length * np.round(sep[..., 0] / config.domain.length)
    if isinstance(config.domain, ChannelDomain):
        sep[..., 2] -= config.domain.depth * np.round(sep[..., 2] / config.domain.depth)
    d = np.sqrt(np.sum(sep**2, axis=-1))
    return d[np.triu_indices(len(bodies), 1)]


def test_bodies_keep_the_gap_from_the_wall_and_each_other_and_validate():
    gap = 1e-4
    bodies = place_bodies(PIPE, SPHERE, 20, gap, None, placement_rng(1))
    assert len(bodies) == 20
    r = np.array([math.hypot(b.position[1], b.position[2]) for b in bodies])
    assert np.all(r + 2e-4 + gap <= 1e-3 * (1 + 1e-9))
    assert np.all(min_image_distances(PIPE, bodies) >= 2 * 2e-4 + gap - 1e-12)
    assert all(0 <= b.position[0] < PIPE.domain.length for b in bodies)
    PIPE.replace(bodies=bodies)  # the solver's own checks accept them


def test_centres_are_uniform_per_unit_cross_section_area():
    """Half the admissible disc's area lies within rho / sqrt(2): half the centres should too."""
    rng = placement_rng(5)
    room = 1e-3 - 2e-4
    inner = [math.hypot(*place_bodies(PIPE, SPHERE, 1, 0.0, None, rng)[0].position[1:]) < room / math.sqrt(2)
             for _ in range(2000)]
    assert np.mean(inner) == pytest.approx(0.5, abs=0.04)  # 3.6 standard deviations


def test_placement_is_a_function_of_the_seed():
    a = place_bodies(PIPE, SPHERE, 5, 1e-4, None, placement_rng(3))
    assert a == place_bodies(PIPE, SPHERE, 5, 1e-4, None, placement_rng(3))
    assert a != place_bodies(PIPE, SPHERE, 5, 1e-4, None, placement_rng(4))


def test_lateral_position_fixes_r_over_R():
    bodies = place_bodies(PIPE, SPHERE, 4, 1e-4, 0.5, placement_rng(2))
    for b in bodies:
        assert math.hypot(b.position[1], b.position[2]) == pytest.approx(0.5e-3, rel=1e-9)


def test_ellipsoids_get_uniform_random_orientations_and_fit():
    q = np.array([random_quaternion(placement_rng(k)) for k in range(3000)])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    # Uniform on SO(3): the body's x axis is uniform on the sphere, so its world z-component is
    # uniform on [-1, 1] (mean 0, variance 1/3).
    axis_z = np.array([shapes.rotation_matrix(qk)[2, 0] for qk in q])
    assert np.mean(axis_z) == pytest.approx(0.0, abs=0.04)
    assert np.var(axis_z) == pytest.approx(1 / 3, abs=0.03)
    ellipsoid = BodyConfig(shape="ellipsoid", radii=(2e-4, 2e-4, 4e-4), position=(0, 0, 0))
    bodies = place_bodies(PIPE, ellipsoid, 4, 1e-4, None, placement_rng(9))
    assert len({b.orientation for b in bodies}) == 4
    PIPE.replace(bodies=bodies)


def test_cylinders_in_a_channel_span_the_depth():
    channel = SimulationConfig(domain=ChannelDomain(width=2e-3, length=3e-3, depth=1e-3), spacing=1e-4,
                               body_force=(5e-3, 0, 0), time=TimeConfig(end_time=1.0, sample_interval=1.0))
    bodies = place_bodies(channel, BodyConfig.cylinder(2.5e-4, (0, 0, 0)), 3, 1e-4, None, placement_rng(0))
    for b in bodies:
        assert b.position[2] == pytest.approx(0.5e-3) and b.orientation == (0.0, 0.0, 0.0, 1.0)
        assert 3.5e-4 - 1e-12 <= b.position[1] <= 2e-3 - 3.5e-4 + 1e-12
    channel.replace(bodies=bodies)


def test_too_many_bodies_is_a_placement_error():
    with pytest.raises(PlacementError, match="placed only"):
        place_bodies(PIPE, SPHERE, 100, 1e-4, None, placement_rng(0))


CAMPAIGN = """
[campaign]
name = "suspension"
replicas = 12
seed = 11

[base]
domain = "pipe"
radius = 1.0e-3
markers_across = 20
reynolds = 1.0
length = 4.0e-3

[base.body]
shape = "sphere"
radius_ratio = 0.2

[base.time]
end_time = 0.01
sample_interval = 0.005

[placement]
{placement}
"""


def test_a_range_of_counts_is_drawn_per_replica_within_bounds(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(CAMPAIGN.format(placement="bodies = [1, 6]"), encoding="utf-8")
    counts = [len(r.config.bodies) for r in expand(load_campaign(path))]
    assert min(counts) >= 1 and max(counts) <= 6 and len(set(counts)) >= 3


def test_volume_fraction_sets_the_count(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(CAMPAIGN.format(placement="volume_fraction = 0.05\ngap = 5e-5"), encoding="utf-8")
    runs = expand(load_campaign(path))
    expected = round(0.05 * math.pi * 1e-3**2 * 4e-3 / (4 / 3 * math.pi * 2e-4**3))
    assert expected == 19
    assert {len(r.config.bodies) for r in runs} == {expected}
    for r in runs:
        assert np.all(min_image_distances(r.config, r.config.bodies) >= 4e-4 + 5e-5 - 1e-12)
