"""Batched replicas: runs advanced together give exactly the results they give alone, never see
each other, and fail alone."""

import numpy as np
import pytest

from solver import BatchedSimulation, BodyConfig, ChannelDomain, FluidConfig, Simulation, SimulationConfig, TimeConfig
from solver import SimulationDiverged, batch_key

DX = 1e-4
WIDTH = 12 * DX


def channel(bodies, *, control_interval=10, **changes):
    """A 12 dx Poiseuille channel (about 2600 markers) at a fixed time step, 30 steps in 3 samples."""
    dt = 1e-4
    return SimulationConfig(
        domain=ChannelDomain(width=WIDTH, length=12 * DX, depth=12 * DX), spacing=DX,
        fluid=FluidConfig(reference_velocity=1e-2), body_force=(0.05, 0.0, 0.0), initial_velocity="steady",
        time=TimeConfig(end_time=30 * dt, sample_interval=10 * dt, fixed_time_step=dt,
                        control_interval=control_interval),
        bodies=tuple(bodies), **changes)


def sphere(x, y):
    return BodyConfig.sphere(2.5 * DX, (x * DX, y * DX, 6 * DX))


def assert_same_run(batched, alone):
    assert set(batched.data_vars) == set(alone.data_vars)
    for name in alone.data_vars:
        np.testing.assert_array_equal(batched[name].values, alone[name].values, err_msg=name)


def test_replicas_match_their_runs_alone_bitwise(device):
    """Three replicas, one without bodies and two whose spheres would overlap if they shared a
    fluid (centres 1.5 dx apart, radii 2.5 dx): each replica's observables equal its lone run's,
    bit for bit (same time step, same per-replica summation order)."""
    configs = [channel([sphere(5, 6)]), channel([sphere(6.5, 6)], seed=3), channel([])]
    batch = BatchedSimulation(configs, device=device)
    assert batch.marker_count == sum(Simulation(c, device=device).marker_count for c in configs)
    results = batch.run()
    for config, result in zip(configs, results):
        assert result.attrs["batch_size"] == 3
        assert_same_run(result, Simulation(config, device=device).run())


def test_a_failing_replica_fails_alone(device):
    """Replica 1's sphere is pushed through the wall: it fails with the cause, time and step, and
    its samples up to then (the one at t = 0); the others finish with exactly the results they
    have alone."""
    configs = [channel([sphere(5, 6)], control_interval=1), channel([sphere(5, 6)], control_interval=1),
               channel([], control_interval=1)]
    batch = BatchedSimulation(configs, device=device)
    x = batch.bodies.position.numpy()
    x[batch.layout.bodies[1].start, 1] = 1.5 * DX  # its surface now lies below the wall y = 0
    batch.bodies.position.assign(x)
    results = batch.run()
    assert isinstance(results[1], SimulationDiverged)
    assert "crossed a wall" in results[1].cause and results[1].step == 1
    samples = results[1].samples
    assert samples.time.values.tolist() == [0.0] and samples.attrs["diverged_step"] == 1
    assert samples.attrs["diverged_cause"] == results[1].cause and samples.attrs["steps"] == 1
    for k in (0, 2):
        assert_same_run(results[k], Simulation(configs[k], device=device).run())


def test_only_runs_that_differ_in_bodies_and_seed_share_a_batch():
    a = channel([sphere(5, 6)])
    assert batch_key(a) == batch_key(channel([], seed=7))
    with pytest.raises(ValueError, match="config 1 differs"):
        BatchedSimulation([a, a.replace(body_force=(1.0, 0.0, 0.0))], device="cpu")
