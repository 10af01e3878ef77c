"""Marker pairing: the nearest fluid-neighbour distance of the pair loop against an exact k-d tree,
the sampled fraction of paired markers, and the note a non-finite failure carries."""

import sys
from pathlib import Path

import numpy as np
import pytest

from solver import Simulation
from solver.geometry import FLUID
from solver.observe import PAIRED_SPACING, pairing
from solver.validation import transient_poiseuille_config

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from marker_spacing import nearest_fluid_distances, periodic_box  # noqa: E402  (the exact k-d tree reference)


def channel(**changes):
    return transient_poiseuille_config(markers_across=10, end_time=0.004, sample_interval=0.002).replace(**changes)


def nearest_in_marker_order(sim) -> np.ndarray:
    return sim.markers.to_numpy(also={"nearest": sim._nearest_fluid_spacing()})["nearest"]


def test_pair_loop_finds_each_fluid_markers_nearest_fluid_neighbour(device):
    """Jittered by up to 0.25 dx each way, the fluid's nearest distances spread over about 0.3-1.2 dx;
    the pair loop over the cell grid (periodic images included) gives the k-d tree's to float32."""
    config = channel(jitter=0.25, seed=3)
    sim = Simulation(config, device=device)
    state = sim.markers.to_numpy()
    fluid = state["kind"] == FLUID
    found = nearest_in_marker_order(sim)[fluid]
    expected = nearest_fluid_distances(state["x"][fluid].astype(np.float64), periodic_box(config))
    assert expected.min() < 0.6 * config.spacing and expected.max() > 1.0 * config.spacing
    np.testing.assert_allclose(found, expected, rtol=2e-6, atol=1e-6 * config.spacing)
    assert np.all(nearest_in_marker_order(sim)[~fluid] == pytest.approx(config.kernel_support))


def test_a_lattice_start_has_no_pairs_and_the_dataset_records_it(device):
    ds = Simulation(channel(), device=device).run()
    assert ds["paired_fraction"].attrs["units"] == "1"
    assert ds["paired_fraction"].values[0] == 0.0
    assert ds["nearest_fluid_spacing"].values[0] == pytest.approx(1.0, abs=1e-5)
    assert np.all(ds["nearest_fluid_spacing"].values > 0.9)


def test_pairing_counts_markers_nearer_than_half_a_spacing():
    nearest = np.array([1.0, 0.98, 0.49, 0.0, 0.5, 0.7, 0.2, 1.1])
    fraction, smallest = pairing(nearest)
    assert PAIRED_SPACING == 0.5
    assert fraction == pytest.approx(3 / 8) and smallest == 0.0
    assert all(np.isnan(pairing(np.zeros(0))))


def test_a_non_finite_failure_says_how_far_the_fluid_had_paired(device):
    sim = Simulation(channel(jitter=0.25, seed=3), device=device)
    sim._sample()
    note = sim._pairing_note(0)
    last = sim.recorders[0].rows[-1]
    assert last["paired_fraction"] == 0.0 and 0.5 < last["nearest_fluid_spacing"] < 0.6
    assert f"{100 * last['paired_fraction']:.1f}% of the fluid markers" in note
    assert f"{last['nearest_fluid_spacing']:.3f} dx apart" in note and "Marker pairing" in note


def test_the_sort_at_a_sample_keeps_each_markers_pressure_with_it(device):
    """The sample bins the markers again (for the nearest spacing): every attribute a sample or
    snapshot reports, the pressure included, stays with its marker when that changes their order."""
    sim = Simulation(channel(jitter=0.25, seed=3), device=device)
    sim.step()
    m = sim.markers
    x = m.x.numpy()
    x[:, 0] += 0.37 * sim.cells.cell_width[0]  # along the periodic flow direction: new cells, a new order
    m.x.assign(x)
    order_before = m.marker_id.numpy().copy()
    before = m.to_numpy()
    sim._nearest_fluid_spacing()
    assert np.any(m.marker_id.numpy() != order_before)
    after = m.to_numpy()
    assert np.ptp(before["pressure"]) > 0.0
    for name in ("pressure", "v", "rho", "kind"):
        np.testing.assert_array_equal(after[name], before[name], err_msg=name)
