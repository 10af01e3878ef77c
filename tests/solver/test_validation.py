"""The Stokes drag check: the drag of a simple cubic array of spheres, and a BCE sphere held in a periodic cube."""

import math

import pytest

from solver import validation


def test_array_drag_factor_is_hasimotos_at_low_volume_fraction_and_sangani_acrivos_beyond():
    """K -> 1 as c -> 0, with Hasimoto's leading correction 1.7601 c^(1/3); at the drag check's c = 0.0082
    the series gives 1.5304, its terms past c moving it by under 2e-4."""
    assert validation.array_drag_factor(1e-12) == pytest.approx(1.0, abs=2e-4)
    c = 1e-6
    assert validation.array_drag_factor(c) == pytest.approx(1 / (1 - 1.7601 * c ** (1 / 3)), rel=2e-6)
    c = 4 / 3 * math.pi / validation.STOKES_CELL_RADII**3
    assert validation.array_drag_factor(c) == pytest.approx(1.5304, abs=1e-4)
    assert validation.array_drag_factor(c) == pytest.approx(1 / (1 - 1.7601 * c ** (1 / 3) + c), rel=2e-4)


def test_hydrodynamic_radius_inverts_the_array_drag():
    """The radius found from the drag of an exact sphere of radius a in a cube of side 8 a is a; 80% of
    that drag is a smaller sphere, whose array drag factor is smaller too, so a_h lies above 0.8 a."""
    radius, cell, mu, u = 3e-4, 2.4e-3, 1e-3, 1e-4
    force = 6 * math.pi * mu * radius * u * validation.array_drag_factor(4 / 3 * math.pi * radius**3 / cell**3)
    assert validation.hydrodynamic_radius(force, u, mu, cell) == pytest.approx(radius, rel=1e-9)
    assert 0.8 * radius < validation.hydrodynamic_radius(0.8 * force, u, mu, cell) < 0.9 * radius


def test_held_bce_sphere_feels_the_array_drag_and_its_radius_converges(device):
    """Spheres of 2 and 3 markers a radius held in the periodic cube, Re = 0.03: at 3 markers (the
    paper's) the drag is within 10% of the exact array's and the hydrodynamic radius 0.90-1.0 a
    (measured 0.949 on a CPU; 0.959 at 4 markers, `pinch validate stokes-drag`), nearer a than at 2
    markers (0.879); the drag has settled (the window's halves within 0.03 a). A slip at the BCE
    surface, or loads summed twice or not at all, would put it far outside."""
    coarse = validation.stokes_drag(validation.stokes_drag_config(markers_per_radius=2), device=device).attrs
    paper = validation.stokes_drag(validation.stokes_drag_config(markers_per_radius=3), device=device).attrs
    assert paper["reynolds_number"] == pytest.approx(validation.STOKES_REYNOLDS, rel=0.1)
    assert 0.90 <= paper["drag_ratio"] <= 1.0
    assert 0.90 <= paper["radius_ratio"] <= 1.0
    assert coarse["radius_ratio"] < paper["radius_ratio"] - 0.03
    assert abs(paper["radius_drift"]) < 0.03 and abs(coarse["radius_drift"]) < 0.03
