"""Per-replica sums spread over slots (solver.kernels.reduction), through the kernels that use them:
the driving's momentum and mass, the fluid's SPH volume."""

import numpy as np
import pytest
import warp as wp

from solver.kernels import driving as dk
from solver.kernels import reduction, sph, volume

REPLICAS = 3
#: More markers than slots, a count the slots do not divide, so that slots get unequal shares.
MARKERS = 5 * reduction.REDUCTION_SLOTS + 37


@pytest.fixture
def markers():
    """Markers of three replicas in shuffled order (not grouped by replica as a cell sort leaves
    them), a fifth of them boundary markers, which no sum takes."""
    rng = np.random.default_rng(7)
    kind = np.where(rng.random(MARKERS) < 0.2, sph.FLUID + 1, sph.FLUID).astype(np.int32)
    return {"kind": kind, "replica": rng.integers(0, REPLICAS, MARKERS).astype(np.int32),
            "v": rng.normal(0.0, 0.3, (MARKERS, 3)).astype(np.float32),
            "mass": rng.uniform(1e-9, 2e-9, MARKERS).astype(np.float32),
            "rho": rng.uniform(990.0, 1010.0, MARKERS).astype(np.float32)}


def _on(device, arrays, name, dtype):
    return wp.array(arrays[name], dtype=dtype, device=device)


def _by_replica(markers, values):
    """The float64 sum of ``values`` over each replica's fluid markers."""
    fluid = markers["kind"] == sph.FLUID
    return np.bincount(markers["replica"][fluid], weights=np.asarray(values, np.float64)[fluid], minlength=REPLICAS)


def test_momentum_and_mass_sums_match_the_host_and_marker_i_adds_to_slot_i_mod_slots(markers, device):
    slot_sums = reduction.SlotSums(REPLICAS, 2, device)
    partial = slot_sums.partial
    wp.launch(dk.add_fluid_momentum, dim=MARKERS, device=device,
              inputs=[_on(device, markers, "kind", wp.int32), _on(device, markers, "replica", wp.int32),
                      _on(device, markers, "v", wp.vec3), _on(device, markers, "mass", float), partial])
    sums = slot_sums.total()
    mass = markers["mass"].astype(np.float64)
    expected = np.stack([_by_replica(markers, mass * markers["v"][:, 0]), _by_replica(markers, mass)], axis=1)
    np.testing.assert_allclose(sums.numpy(), expected, rtol=1e-12)
    fluid = markers["kind"] == sph.FLUID
    slots = np.zeros((REPLICAS, reduction.REDUCTION_SLOTS))
    np.add.at(slots, (markers["replica"][fluid], np.flatnonzero(fluid) % reduction.REDUCTION_SLOTS), mass[fluid])
    np.testing.assert_allclose(partial.numpy()[:, :, 1], slots, rtol=1e-12)


def test_fluid_volume_sum_matches_the_host(markers, device):
    slot_sums = reduction.SlotSums(REPLICAS, 1, device)
    wp.launch(volume.add_fluid_volume, dim=MARKERS, device=device,
              inputs=[_on(device, markers, "kind", wp.int32), _on(device, markers, "replica", wp.int32),
                      _on(device, markers, "mass", float), _on(device, markers, "rho", float), slot_sums.partial])
    sums = slot_sums.total()
    expected = _by_replica(markers, markers["mass"].astype(np.float64) / markers["rho"])
    np.testing.assert_allclose(sums.numpy()[:, 0], expected, rtol=1e-12)
