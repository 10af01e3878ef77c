"""Checkpoints: a batch interrupted mid-run and resumed from its checkpoint ends exactly as the same
batch run without interruption; a checkpoint of other runs is refused."""

import time
from dataclasses import replace

import numpy as np
import pytest

from solver import BatchedSimulation, CheckpointMismatch, SimulationDiverged, StoppedAtDeadline, TimeConfig
from solver.checkpoint import read_meta

from .test_batch import DX, assert_same_run, channel, sphere


class Interrupted(Exception):
    """Stands for the process being killed."""


def batch(device, integrator="midpoint", conserve_volume=False, end_time=1e-2):
    """Three replicas at an adaptive time step: a free sphere, a sphere pushed through the wall (it
    fails at the first health check) and plain fluid."""
    adaptive = TimeConfig(end_time=end_time, sample_interval=2.5e-3, control_interval=4, integrator=integrator)
    configs = [c.replace(time=adaptive, fluid=replace(c.fluid, conserve_volume=conserve_volume))
               for c in (channel([sphere(5, 6)]), channel([sphere(6, 6)]), channel([]))]
    sim = BatchedSimulation(configs, device=device)
    x = sim.bodies.position.numpy()
    x[sim.layout.bodies[1].start, 1] = 1.5 * DX
    sim.bodies.position.assign(x)
    return configs, sim


def interrupt_after_samples(count):
    def observer(sim):
        if sim.samples_taken == count:
            raise Interrupted
    return observer


@pytest.mark.parametrize(("integrator", "conserve_volume"),
                         [("midpoint", False), ("adams_bashforth3", False), ("midpoint", True)])
def test_a_resumed_batch_ends_bit_for_bit_as_an_uninterrupted_one(device, tmp_path, integrator, conserve_volume):
    """Also with the Adams-Bashforth scheme, whose rate history (fluid and bodies) and previous
    step lengths the checkpoint keeps, and with the fluid's volume held, whose target the resumed
    batch takes from its initial markers, not from the checkpoint's."""
    configs, reference = batch(device, integrator, conserve_volume)
    expected = reference.run()
    assert isinstance(expected[1], SimulationDiverged) and expected[0].attrs["steps"] > 20

    path = tmp_path / "batch.npz"
    _, first = batch(device, integrator, conserve_volume)
    with pytest.raises(Interrupted):
        first.run(interrupt_after_samples(3), checkpoint=path, checkpoint_interval=0.0)
    assert path.exists() and not list(tmp_path.glob("*.tmp-*"))

    resumed = BatchedSimulation(configs, device=device)
    resumed.load_checkpoint(path)
    assert 0 < resumed.time < 1e-2 and resumed.samples_taken >= 2 and resumed.running() == [0, 2]
    assert resumed.continued_from is None
    results = resumed.run()
    assert isinstance(results[1], SimulationDiverged)
    assert (results[1].step, results[1].cause) == (expected[1].step, expected[1].cause)
    for r in (0, 2):
        assert_same_run(results[r], expected[r])
        assert results[r].attrs["steps"] == expected[r].attrs["steps"]
        assert (results[r].attrs["restarts"], expected[r].attrs["restarts"]) == (1, 0)
        np.testing.assert_array_equal(results[r].time.values, expected[r].time.values)


@pytest.mark.parametrize("integrator", ["midpoint", "adams_bashforth3"])
def test_runs_taken_further_from_their_final_state_end_as_if_run_to_the_later_end_at_once(device, tmp_path,
                                                                                          integrator):
    """The batch run to 5e-3 s, its final state saved, then loaded (extend) into the same runs ending
    at 1e-2 s: samples, steps and the failed replica's failure as the batch run to 1e-2 s at once,
    bit for bit, under either scheme (the Adams-Bashforth history goes on from the file); where they
    went on from is kept through later checkpoints."""
    configs, reference = batch(device, integrator)
    expected = reference.run()
    _, short = batch(device, integrator, end_time=5e-3)
    short.run()
    path = tmp_path / "final.npz"
    short.save_checkpoint(path)
    assert read_meta(path)["wall_time"] == short.stepping_time > 0, "the final state counts the stepping to it"

    longer = BatchedSimulation(configs, device=device)
    longer.load_checkpoint(path, extend=True)
    assert longer.time == pytest.approx(5e-3) and longer.samples_taken == 3 and longer.running() == [0, 2]
    assert longer.continued_from == pytest.approx(5e-3) and short.continued_from is None
    results = longer.run()
    assert results[0].attrs["wall_time"] > short.stepping_time, "the runs' wall time counts the shorter runs' too"
    longer.save_checkpoint(tmp_path / "later.npz")
    again = BatchedSimulation(configs, device=device)
    again.load_checkpoint(tmp_path / "later.npz")
    assert again.continued_from == pytest.approx(5e-3), "a later checkpoint keeps where the runs went on from"
    assert (results[1].step, results[1].cause) == (expected[1].step, expected[1].cause)
    for r in (0, 2):
        assert_same_run(results[r], expected[r])
        assert results[r].attrs["steps"] == expected[r].attrs["steps"]
        np.testing.assert_array_equal(results[r].time.values, expected[r].time.values)


def test_only_the_same_runs_ending_later_on_the_sample_grid_are_taken_further(device, tmp_path):
    """Loading without extend refuses a shorter run's state; with it, runs that differ in more than
    the end time, or whose earlier end falls between sample times, are refused, and nothing changes."""
    configs, _ = batch(device)
    path = tmp_path / "final.npz"
    batch(device, end_time=5e-3)[1].save_checkpoint(path)
    with pytest.raises(CheckpointMismatch, match="was written for other runs"):
        BatchedSimulation(configs, device=device).load_checkpoint(path)
    slower = [c.replace(fluid=replace(c.fluid, viscosity=2 * c.fluid.viscosity)) for c in configs]
    with pytest.raises(CheckpointMismatch, match="run 0: they differ in more than their end time"):
        BatchedSimulation(slower, device=device).load_checkpoint(path, extend=True)
    off_grid = tmp_path / "off_grid.npz"
    batch(device, end_time=6e-3)[1].save_checkpoint(off_grid)
    other = BatchedSimulation(configs, device=device)
    with pytest.raises(CheckpointMismatch, match="end time 0.006 s is not one of its sample times"):
        other.load_checkpoint(off_grid, extend=True)
    assert other.step_count == 0 and other.samples_taken == 0


def test_a_checkpoint_of_other_runs_is_refused_and_changes_nothing(device, tmp_path):
    configs, sim = batch(device)
    path = tmp_path / "batch.npz"
    sim.save_checkpoint(path)
    other = BatchedSimulation(configs[::-1], device=device)
    x = other.markers.x.numpy()
    with pytest.raises(CheckpointMismatch, match="batch.npz was written for other runs"):
        other.load_checkpoint(path)
    assert other.step_count == 0 and other.samples_taken == 0
    np.testing.assert_array_equal(other.markers.x.numpy(), x)


def test_a_lone_simulation_resumes_from_its_checkpoint(device, tmp_path):
    """The README's use: Simulation(config).run(checkpoint=...), then load_checkpoint and run() again."""
    from solver import Simulation

    config = channel([sphere(5, 6)]).replace(time=TimeConfig(end_time=1e-2, sample_interval=2.5e-3, control_interval=4))
    expected = Simulation(config, device=device).run()
    path = tmp_path / "run.npz"
    with pytest.raises(Interrupted):
        Simulation(config, device=device).run(interrupt_after_samples(2), checkpoint=path, checkpoint_interval=0.0)
    resumed = Simulation(config, device=device)
    resumed.load_checkpoint(path)
    assert resumed.step_count > 0
    result = resumed.run()
    assert_same_run(result, expected)
    assert result.attrs["restarts"] == 1 and result.attrs["steps"] == expected.attrs["steps"]


def test_a_batch_stopped_at_its_deadline_checkpoints_there_and_resumes_bit_for_bit(device, tmp_path):
    """With stop_at already past, the batch stops at its first health check, the checkpoint written
    at that very step (a job's time limit loses nothing); resumed, it ends as the batch run
    through. Without a checkpoint to write, stop_at is refused."""
    configs, reference = batch(device, "adams_bashforth3")
    expected = reference.run()
    path = tmp_path / "batch.npz"
    _, first = batch(device, "adams_bashforth3")
    with pytest.raises(ValueError, match="needs a checkpoint"):
        first.run(stop_at=time.time())
    with pytest.raises(StoppedAtDeadline) as stopped:
        first.run(checkpoint=path, checkpoint_interval=1e9, stop_at=time.time())
    control = configs[0].time.control_interval
    assert stopped.value.step == control
    resumed = BatchedSimulation(configs, device=device)
    resumed.load_checkpoint(path)
    assert resumed.step_count == control
    results = resumed.run()
    for r in (0, 2):
        assert_same_run(results[r], expected[r])
        assert results[r].attrs["steps"] == expected[r].attrs["steps"]
    assert isinstance(results[1], SimulationDiverged) and results[1].step == expected[1].step
