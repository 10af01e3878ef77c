"""Runs as an executor's worker performs them: a batch of configs in, each run's dataset and summary out.

``run_batch`` advances the runs of one batch together in one ``solver.BatchedSimulation``
(a lone run is a batch of one). Given a ``Checkpointing``, it resumes from the batch's checkpoint
file if one is there and writes it as it goes, so a batch cut short (a killed manager or worker,
a pre-empted node) loses at most the interval. The task never raises for a run that fails: a replica that
diverges fails alone, an exception that stops the whole batch (a CUDA error, a bad config) fails
each of its runs, and each failure comes back as its error text, data the manager records. The
worker touches no file but the checkpoint; the manager writes the store. Warp is imported and initialised here, in
the worker, never in the manager (a dask worker is a fresh process: CUDA is never initialised
before a fork).
"""

from __future__ import annotations

import os
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

#: Environment variable a worker process reads for its device ("cpu", "cuda:0"); unset: the solver's default.
DEVICE_VARIABLE = "PINCH_DEVICE"


@dataclass(frozen=True)
class Checkpointing:
    """Where a batch keeps its checkpoint (a path the worker can write), the wall time between writes
    [s], and stop_at: a wall-clock time (``time.time()``) at which the batch writes it and stops,
    its runs to be resumed by a later ``pinch run`` (None: no deadline).

    final: the file of the batch's final state (Store.final_state_path), or None. A batch with no
    checkpoint of its own goes on from it where it holds the same runs with an earlier end time
    (solver.continues), instead of starting afresh; with keep_final the batch writes its state
    there when it has finished, unless the file already holds a state further on.
    """

    path: str
    interval: float
    stop_at: float | None = None
    final: str | None = None
    keep_final: bool = False


@dataclass
class TaskResult:
    """What a worker returns: ``dataset`` (an xarray.Dataset) or ``error``, and the status fields it knows.

    diverged: the error is the run's own (its replica diverged), not one of its whole batch; then
    ``dataset`` holds its samples up to the divergence (SimulationDiverged.samples).
    stopped: the batch stopped at its deadline (Checkpointing.stop_at) with its checkpoint written;
    neither dataset nor error: the run is to be resumed.
    """

    run_id: str
    dataset: Any = None
    error: str | None = None
    summary: dict[str, Any] = field(default_factory=dict)
    diverged: bool = False
    stopped: bool = False


def describe_error(exc: BaseException) -> str:
    """One line: the exception's type and message, and where in the code it was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}{where}"


def _resume(sim, checkpoint: Checkpointing) -> None:
    """Loads the batch's own checkpoint if there is one (deleting one that does not belong to it),
    else the final state it may go on from (Checkpointing.final); else it starts afresh."""
    from solver import CheckpointMismatch

    if os.path.exists(checkpoint.path):
        try:
            sim.load_checkpoint(checkpoint.path)
            return
        except CheckpointMismatch:
            os.remove(checkpoint.path)
    if checkpoint.final and os.path.exists(checkpoint.final):
        try:
            sim.load_checkpoint(checkpoint.final, extend=True)
        except CheckpointMismatch:
            pass


def _keep_final_state(sim, path: str) -> None:
    """Writes the finished batch's state to ``path`` unless the file holds one further on."""
    from solver.checkpoint import read_meta

    if os.path.exists(path) and read_meta(path)["time"] > sim.time:
        return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    sim.save_checkpoint(path)


def run_batch(items: list[tuple[str, str]], device: str | None = None,
              checkpoint: Checkpointing | None = None) -> list[TaskResult]:
    """Runs the SimulationConfigs of ``items`` (run id, config JSON) as one batch on ``device`` (None:
    $PINCH_DEVICE, else the solver's default); one TaskResult per item, in order.

    Every summary's wall_time [s] is the batch's, set-up and run, plus the stepping time of earlier
    attempts it resumed from (the datasets' own wall_time: the stepping only); markers are the
    run's own; batch_size counts the runs of the batch; restarts, the checkpoints it resumed from;
    continued_from, the simulated time [s] of the final state it went on from (Checkpointing.final,
    BatchedSimulation.continued_from), else None. A checkpoint that does not belong to the batch
    (solver.CheckpointMismatch) is deleted and the batch starts afresh.
    """
    from . import provenance

    device = device or os.environ.get(DEVICE_VARIABLE) or None
    shared: dict[str, Any] = {"host": provenance.host(), "versions": provenance.versions(),
                              "git_commit": provenance.git_commit(), "device": device, "batch_size": len(items)}
    markers: list[int] = []  # per run, once the batch is set up
    start = time.perf_counter()
    try:
        import warp

        from solver import BatchedSimulation, SimulationConfig, SimulationDiverged, StoppedAtDeadline

        sim = BatchedSimulation([SimulationConfig.from_json(config_json) for _, config_json in items], device=device)
        shared.update(device=sim.device, device_name=warp.get_device(sim.device).name)
        markers = list(sim.replica_marker_counts)
        if checkpoint is None:
            resumed = 0.0
            outcomes = sim.run()
        else:
            _resume(sim, checkpoint)
            resumed = sim.stepping_time  # of the sessions before this one [s]
            try:
                outcomes = sim.run(checkpoint=checkpoint.path, checkpoint_interval=checkpoint.interval,
                                   stop_at=checkpoint.stop_at)
            except StoppedAtDeadline as stop:
                summary = {**shared, "simulated_time": stop.time, "steps": stop.step, "restarts": sim.restarts}
                return [TaskResult(run_id, summary={**summary, "markers": n}, stopped=True)
                        for (run_id, _), n in zip(items, markers)]
            if checkpoint.keep_final and checkpoint.final:
                _keep_final_state(sim, checkpoint.final)
        start -= resumed
        shared.update(restarts=sim.restarts, continued_from=sim.continued_from)
    except Exception as exc:  # noqa: BLE001 - any failure of a batch is recorded for each of its runs, never raised
        error, wall = describe_error(exc), time.perf_counter() - start
        summaries = [{**shared, "wall_time": wall} for _ in items]
        for summary, n in zip(summaries, markers):
            summary["markers"] = n
        return [TaskResult(run_id, error=error, summary=summary) for (run_id, _), summary in zip(items, summaries)]
    wall = time.perf_counter() - start
    results = []
    for (run_id, _), n, outcome in zip(items, markers, outcomes):
        summary = {**shared, "markers": n, "wall_time": wall}
        if isinstance(outcome, SimulationDiverged):
            summary.update(simulated_time=outcome.time, steps=outcome.step)
            results.append(TaskResult(run_id, dataset=outcome.samples, error=f"SimulationDiverged: {outcome}",
                                      summary=summary, diverged=True))
        else:
            summary.update(simulated_time=float(outcome.time.values[-1]), steps=int(outcome.attrs["steps"]))
            results.append(TaskResult(run_id, dataset=outcome, summary=summary))
    return results
