"""The step as launched: the time step on the device, and captured steps (CUDA graphs)."""

import numpy as np
import pytest
import warp as wp

from solver import BodyConfig, BoxDomain, FluidConfig, Simulation, SimulationConfig, TimeConfig

DX = 1e-4


def sphere_in_box(end_time=0.05):
    """A sphere moving across a periodic face of a box of fluid: the bodies' launches in the step too."""
    sphere = BodyConfig.sphere(3 * DX, (10.5 * DX, 6 * DX, 6 * DX), velocity=(2e-3, 3e-4, 0.0))
    return SimulationConfig(domain=BoxDomain(size=(12 * DX,) * 3), spacing=DX, fluid=FluidConfig(reference_velocity=2e-3),
                            time=TimeConfig(end_time=end_time, sample_interval=end_time), bodies=(sphere,))


def test_captured_steps_replay_the_uncaptured_ones_to_the_bit(device):
    """25 steps (two density re-initialisations, two adaptive time-step changes) replayed from
    the captured graphs equal the launched ones bitwise; off CUDA, capture is refused."""
    if not wp.get_device(device).is_cuda:
        with pytest.raises(ValueError, match="capture_steps"):
            Simulation(sphere_in_box(), device=device, capture_steps=True)
        return
    runs = [Simulation(sphere_in_box(), device=device, capture_steps=capture) for capture in (False, True)]
    for sim in runs:
        for _ in range(25):
            sim.step()
    assert runs[1].integrator._graphs, "the second run must have replayed captured steps"
    assert len({sim.dt for sim in runs}) == 1
    launched, replayed = (sim.markers.to_numpy() for sim in runs)
    for name in launched:
        np.testing.assert_array_equal(launched[name], replayed[name], err_msg=name)
    bodies = [sim.bodies.sample() for sim in runs]
    for name in bodies[0]:
        np.testing.assert_array_equal(bodies[0][name], bodies[1][name], err_msg=name)


def test_a_changed_time_step_moves_the_markers_by_the_new_step(device):
    """The stage reads dt from the device: after set_time_step(dt2) a whole stage moves each
    fluid marker by <v> dt2 from the step's start, not by the step set before."""
    sim = Simulation(sphere_in_box(), device=device)
    m, integrator = sim.markers, sim.integrator
    wp.copy(m.x0, m.x)
    speed = np.array([1e-3, -2e-3, 5e-4], dtype=np.float32)
    m.transport_velocity.assign(np.tile(speed, (sim.marker_count, 1)))
    start = m.x.numpy().copy()
    fluid = m.kind.numpy() == 0
    for dt in (1e-5, 3e-5):
        integrator.set_time_step(dt)
        integrator.advance_stage(1.0, last_stage=False)
        moved = m.x.numpy()[fluid] - start[fluid]
        np.testing.assert_allclose(moved, np.tile(speed * dt, (fluid.sum(), 1)), rtol=0, atol=1e-6 * DX)
