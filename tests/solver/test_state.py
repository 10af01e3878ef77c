"""Device marker storage: the packed records the pair loops read are the same memory as the
per-attribute arrays the other kernels use, and a reorder moves each record whole."""

import numpy as np
import warp as wp

from solver import BoxDomain, FluidConfig, SimulationConfig, TimeConfig
from solver.geometry import build_markers
from solver.state import DeviceMarkers

DX = 1e-4


def _markers(device) -> DeviceMarkers:
    config = SimulationConfig(domain=BoxDomain(size=(9 * DX, 10 * DX, 11 * DX)), spacing=DX, jitter=0.2, seed=3,
                              fluid=FluidConfig(reference_velocity=1e-2),
                              time=TimeConfig(end_time=1e-3, sample_interval=1e-3))
    return DeviceMarkers.from_markers(build_markers(config), config.fluid.density, device)


def test_packed_records_are_the_attribute_arrays(device):
    """(x, mass), (v, rho) and (transport velocity, p / rho^2) are one vec4 record each: what is
    written through an attribute is read in its record, and the other way round."""
    m = _markers(device)
    rng = np.random.default_rng(0)
    n = m.count
    for records, vector, scalar in ((m.position_mass, m.x, m.mass), (m.velocity_density, m.v, m.rho),
                                    (m.transport_pressure, m.transport_velocity, m.pressure_over_rho2)):
        a, b = rng.normal(size=(n, 3)).astype(np.float32), rng.normal(size=n).astype(np.float32)
        vector.assign(a)
        scalar.assign(b)
        np.testing.assert_array_equal(records.numpy(), np.column_stack([a, b]))
        records.assign(np.column_stack([b, a[:, ::-1]]))
        np.testing.assert_array_equal(vector.numpy(), np.column_stack([b, a[:, 2], a[:, 1]]))
        np.testing.assert_array_equal(scalar.numpy(), a[:, 0])


def test_reorder_moves_each_record_whole(device):
    m = _markers(device)
    before = {name: getattr(m, name).numpy().copy() for name in ("position_mass", "velocity_density", "marker_id")}
    order = np.random.default_rng(1).permutation(m.count).astype(np.int32)
    m.reorder(wp.array(order, dtype=wp.int32, device=device))
    for name, values in before.items():
        np.testing.assert_array_equal(getattr(m, name).numpy(), values[order], err_msg=name)
