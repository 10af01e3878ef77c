"""Drives one campaign to completion: lock, store, resume, batch, submit, retry, record, report progress.

Resuming is the normal case: a run whose result.nc exists is done and never recomputed (its
status is repaired from the result if the previous manager died between the two writes); a run
left "running" by a manager that died, a pending run, and a failed run are run again. Within one
``pinch run`` a run whose batch failed as a whole gets ``1 + retries`` attempts, and a run that
diverged gets one (the solver is deterministic, so another attempt would diverge again: its
samples up to the divergence are kept as diverged.nc instead); ``attempts`` in status.json counts
them over every ``pinch run``. Runs are submitted in batches (ensemble.batching) of at most
``batch_markers`` markers, as many batches in flight as the executor has capacity; a failed run
goes back into the queue alone and joins a later batch of its key. Results are written by this
process only (workers return them), under a temporary name then renamed. With a checkpoint
interval, each batch's worker keeps a checkpoint in the store (Store.checkpoint_path): the same
batch formed again after an interruption resumes from it. When the batch is back its checkpoint
is deleted, unless the whole batch failed at once (a lost worker, a CUDA error: not a diverging
replica) and every run of it goes back into the queue, where the same runs form the same batch
again and resume from it; every checkpoint is deleted once the campaign is done.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from solver.config import continuation_key

from .batching import run_queue
from .estimate import MarkerCounts
from .expand import Run, manifest
from .lock import ManagerLock
from .progress import Progress
from .schema import Campaign
from .store import RunStatus, Store
from .task import Checkpointing, TaskResult


@dataclass(frozen=True)
class Outcome:
    """How a ``pinch run`` ended: runs in the campaign, done (before and now), failed after all
    attempts, computed now, and left pending at the deadline (stopped, or not started)."""

    total: int
    done: int
    failed: int
    computed: int
    pending: int = 0


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _apply(status: RunStatus, summary: dict) -> None:
    for key, value in summary.items():
        if hasattr(status, key):
            setattr(status, key, value)


def _repair(store: Store, run_id: str, status: RunStatus) -> None:
    """Marks done a run whose complete result exists but whose status was not updated."""
    a = store.result_attrs(run_id)
    status.state, status.error = "done", None
    status.wall_time, status.simulated_time, status.steps = a.get("wall_time"), a["simulated_time"], a.get("steps")
    status.markers = int(a.get("fluid_markers", 0)) + int(a.get("boundary_markers", 0))
    status.device, status.device_name, status.host = a.get("device"), a.get("device_name"), a.get("host")
    status.versions = {"pinch": a.get("pinch_version"), "warp": a.get("warp_version"), "numpy": a.get("numpy_version")}
    status.git_commit = a.get("git_commit")
    status.batch_size = int(a["batch_size"]) if "batch_size" in a else None
    status.restarts = int(a["restarts"]) if "restarts" in a else None
    store.set_status(run_id, status)


def result_attributes(campaign: Campaign, run: Run, summary: dict) -> dict:
    """Attributes added to a run's dataset in result.nc: who it is and what computed it."""
    versions = summary.get("versions") or {}
    return {"run_id": run.id, "campaign": campaign.name, "replica": run.replica, "seed": run.seed,
            "pinch_version": versions.get("pinch"), "numpy_version": versions.get("numpy"),
            "git_commit": summary.get("git_commit"), "batch_size": summary.get("batch_size")}


def run_campaign(campaign: Campaign, runs: list[Run], store: Store, executor_factory: Callable[[], object],
                 retries: int = 2, say: Callable[[str], None] = _say, progress: Progress | None = None,
                 batch_markers: int = 0, checkpoint_interval: float | None = None,
                 stop_at: float | None = None, keep_final_state: bool = False) -> Outcome:
    """Runs every run of ``campaign`` not yet done into ``store``, in batches of at most ``batch_markers``
    markers (0 or 1: one run per batch), each batch checkpointed every ``checkpoint_interval``
    seconds of wall time (None: never); ``executor_factory`` is called only if there is work.
    stop_at: a wall-clock time (``time.time()``) after which no batch starts and each batch running
    writes its checkpoint at its next health check and stops, its runs left pending for the next
    ``pinch run`` (a job's time limit); it needs checkpoints. keep_final_state: each batch that
    finishes keeps its state (Store.final_state_path), so that the same runs with a later end time
    go on from it; a batch goes on from such a state wherever one is kept. Raises LockHeld if
    another manager drives the store."""
    if stop_at is not None and checkpoint_interval is None:
        raise ValueError("a deadline (stop_at) needs checkpoints (checkpoint_interval) to stop at")
    if keep_final_state and checkpoint_interval is None:
        raise ValueError("keeping the final states (keep_final_state) needs checkpoints (checkpoint_interval)")
    store.directory.mkdir(parents=True, exist_ok=True)
    with ManagerLock(store.directory) as lock:
        if lock.stale:
            say(f"note: the previous manager ({lock.stale}) stopped without releasing {store.directory}; taking over")
        previous = store.prepare(campaign.text, manifest(campaign, runs),
                                 {run.id: run.config.to_json(indent=2, sort_keys=True) for run in runs})
        if previous is not None:
            unlisted = len({r["id"] for r in previous["runs"]} - {r.id for r in runs})
            say(f"note: {store.manifest_path} now lists this expansion ({len(runs)} runs, scale "
                f"{campaign.scale or 'none'}, was {previous.get('scale') or 'none'})"
                + (f"; {unlisted} runs of the previous one stay in runs/, unlisted" if unlisted else ""))
        todo, done, redone = [], 0, Counter()
        for run in runs:
            store.remove_temporaries(run.id)
            status = store.status(run.id)
            if store.has_result(run.id):
                if status.state != "done":
                    _repair(store, run.id, status)
                done += 1
                continue
            redone[status.state] += 1
            todo.append(run)
        left = ", ".join(f"{n} {state}" for state, n in sorted(redone.items()))
        say(f"{campaign.name}: {len(runs)} runs, {done} done" + (f", to run: {left}" if todo else ""))
        if not todo:
            store.remove_checkpoints()
            return Outcome(total=len(runs), done=done, failed=0, computed=0)
        progress = progress or Progress(len(runs), already=done)
        executor = executor_factory()
        try:
            outcome = _drive(campaign, todo, store, executor, retries, progress, done, len(runs), batch_markers,
                             checkpoint_interval, stop_at, keep_final_state)
        finally:
            executor.close()
        if outcome.done == outcome.total:
            store.remove_checkpoints()
        return outcome


def _drive(campaign, todo, store, executor, retries, progress, done, total, batch_markers,
           checkpoint_interval, stop_at, keep_final_state) -> Outcome:
    queue = run_queue(batch_markers, MarkerCounts())
    for run in todo:
        queue.put(run)
    in_flight: dict[str, tuple[Run, int]] = {}  # run id -> the run and its batch's number
    batches_left: Counter = Counter()           # batch number -> its runs not back yet
    checkpoints: dict[int, Checkpointing] = {}  # batch number -> its checkpoint
    sizes: dict[int, int] = {}                  # batch number -> its runs
    resumable: Counter = Counter()              # batch number -> its runs back in the queue after a batch-wide failure
    submitted = 0
    tries: Counter = Counter()
    failed = computed = stopped = 0

    def before_deadline() -> bool:
        return stop_at is None or time.time() < stop_at

    try:
        while (queue and before_deadline()) or in_flight:
            while queue and len(batches_left) < executor.capacity() and before_deadline():
                batch = queue.take()
                for run in batch:
                    status = store.status(run.id)
                    status.state, status.attempts = "running", status.attempts + 1
                    store.set_status(run.id, status)
                    tries[run.id] += 1
                    in_flight[run.id] = (run, submitted)
                batches_left[submitted] = sizes[submitted] = len(batch)
                checkpoint = None
                if checkpoint_interval is not None:
                    final = store.final_state_path([continuation_key(run.config) for run in batch])
                    checkpoint = Checkpointing(str(store.checkpoint_path([run.id for run in batch])), checkpoint_interval,
                                               stop_at, final=str(final) if keep_final_state or final.exists() else None,
                                               keep_final=keep_final_state)
                    checkpoints[submitted] = checkpoint
                submitted += 1
                executor.submit_batch([(run.id, run.config.to_json()) for run in batch], checkpoint)
            for result in executor.wait(timeout=1.0):
                run, number = in_flight.pop(result.run_id)
                if result.stopped:
                    _leave_pending(store, run.id, result.summary)
                    stopped += 1
                    resumable[number] += 1
                elif _record(campaign, run, result, store):
                    done += 1
                    computed += 1
                elif tries[run.id] <= retries and not result.diverged:
                    queue.put(run)
                    resumable[number] += 1
                else:
                    failed += 1
                batches_left[number] -= 1
                if not batches_left[number]:
                    del batches_left[number]
                    checkpoint = checkpoints.pop(number, None)
                    if checkpoint is not None and resumable[number] < sizes[number]:
                        Path(checkpoint.path).unlink(missing_ok=True)
            progress.update(done, failed, len(in_flight))
    except BaseException:
        for run_id in in_flight:
            status = store.status(run_id)
            status.state = "pending"
            store.set_status(run_id, status)
        raise
    finally:
        progress.finish()
    return Outcome(total=total, done=done, failed=failed, computed=computed, pending=stopped + len(queue))


def _leave_pending(store: Store, run_id: str, summary: dict) -> None:
    """A run whose batch stopped at the deadline: pending, with how far it came."""
    status = store.status(run_id)
    _apply(status, summary)
    status.state, status.error = "pending", None
    store.set_status(run_id, status)


def _record(campaign: Campaign, run: Run, result: TaskResult, store: Store) -> bool:
    """Stores a finished task's result and status; True if the run is done."""
    status = store.status(run.id)
    _apply(status, result.summary)
    if result.error is None:
        store.write_result(run.id, result.dataset, result_attributes(campaign, run, result.summary))
        status.state, status.error = "done", None
    else:
        if result.dataset is not None:
            store.write_diverged(run.id, result.dataset, result_attributes(campaign, run, result.summary))
        status.state, status.error = "failed", result.error
    store.set_status(run.id, status)
    return result.error is None
