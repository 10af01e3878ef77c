"""`pinch status` on a batch in progress: its checkpoint line and each run's bodies so far."""

from __future__ import annotations

import dataclasses

import numpy as np

from ensemble.expand import expand
from ensemble.manager import manifest
from ensemble.schema import load_campaign
from ensemble.status import progress_line, status_table, stepping_left
from ensemble.store import Store
from solver import BatchedSimulation, SimulationDiverged, checkpoint_progress
from solver.dimensionless import convective_time
from solver.simulation import ReplicaProgress

from .conftest import REPO


def test_a_checkpointed_batch_shows_each_runs_t_star_and_lateral_positions_so_far(tmp_path):
    """The cylinder campaign's ci run is advanced a few samples and checkpointed into its store;
    the status table then lists the run under its checkpoint with the t* and y/w of its last
    sample, the numbers of the dataset the same simulation returns."""
    campaign = load_campaign(REPO / "campaigns" / "cylinder_2d.toml", scale="ci")
    runs = expand(campaign)
    (body,) = runs[0].config.bodies
    config = runs[0].config.replace(bodies=(dataclasses.replace(body, velocity=(0.05, 0.02, 0.0)),))  # it moves
    store = Store.for_campaign(tmp_path, campaign.name)
    store.prepare(campaign.text, manifest(campaign, runs), {runs[0].id: config.to_json(indent=2, sort_keys=True)})
    simulation = BatchedSimulation([config], device="cpu")
    (dataset,) = simulation.run()
    checkpoint = store.checkpoint_path([r.id for r in runs])
    simulation.save_checkpoint(checkpoint, wall_time=12.0)

    (progress,) = checkpoint_progress(checkpoint)
    np.testing.assert_array_equal(progress.times, dataset.time.values)
    np.testing.assert_allclose(progress.lateral, dataset.body_wall_distance.values, rtol=1e-12)
    t_star = dataset.time.values[-1] / convective_time(config.domain, config.fluid, config.body_force)
    first, last = dataset.body_wall_distance.values[[0, -1], 0]
    assert last != first, "the body did not move: the test cannot tell the last sample from the first"
    flow = dataset.bulk_velocity.values[-1] / dataset.attrs["mean_velocity"]
    np.testing.assert_allclose(progress.flow_rate, dataset.bulk_velocity.values / dataset.attrs["mean_velocity"])
    table = status_table(store, store.manifest()["runs"])
    assert f"    {runs[0].id:<10} t* {t_star:.3g}, y/w {first:.3f} -> {last:.3f}, flow {flow:.3f} V" in table.splitlines()
    assert ", 12 s of stepping (about 0:00:00 more at that rate); written" in table, "the batch ran to its end"


def test_a_failed_run_shows_its_cause_and_a_run_of_many_bodies_their_median():
    config = expand(load_campaign(REPO / "campaigns" / "cylinder_2d.toml", scale="ci"))[0].config
    unit = convective_time(config.domain, config.fluid, config.body_force)
    times = np.array([0.0, 2.0 * unit])
    failed = ReplicaProgress(config, SimulationDiverged(0.25, 40, "non-finite state"), times, None)
    assert progress_line(failed) == "failed at t = 0.25 s: non-finite state"
    lateral = np.array([[0.1, 0.2, 0.3, 0.4], [0.2, 0.3, 0.4, 0.5]])
    assert progress_line(ReplicaProgress(config, None, times, lateral)) == "t* 2, 4 bodies, median y/w 0.250 -> 0.350"
    assert progress_line(ReplicaProgress(config, None, times, None)) == ""
    flow = np.array([1.0, 0.938])
    assert progress_line(ReplicaProgress(config, None, times, lateral[:, :1], flow)) == "t* 2, y/w 0.100 -> 0.200, flow 0.938 V"
    old_checkpoint = ReplicaProgress(config, None, times, lateral[:, :1], np.array([np.nan, np.nan]))
    assert progress_line(old_checkpoint) == "t* 2, y/w 0.100 -> 0.200"


def test_the_time_left_is_the_rate_so_far_applied_to_the_simulated_time_still_to_go():
    """A quarter of the way after 100 s of stepping: 300 s more; none before the first step, none
    after the end."""
    assert stepping_left(0.25, 1.0, 100.0) == 300.0
    assert stepping_left(1.0, 1.0, 100.0) == 0.0
    assert stepping_left(0.0, 1.0, 0.0) is None
