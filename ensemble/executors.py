"""Executors: where runs are computed. ``local`` in this process; ``dask`` on dask.distributed workers.

Both take batches of runs, ``submit_batch([(run_id, config_json), ...], checkpoint)``, computed
together by one worker (``ensemble.task.run_batch``, checkpointing as ``checkpoint`` says), and hand back the finished runs from ``wait(timeout)`` as
``TaskResult`` objects, one per run; a run that fails comes back with its error, never as an
exception. ``capacity()`` counts batches at once.

The dask executor either starts a LocalCluster-like SpecCluster here (one single-threaded worker
process per GPU, pinned through CUDA_VISIBLE_DEVICES so that it sees its GPU as cuda:0, and/or
CPU-only workers) or connects to a scheduler someone already runs. Workers are spawned, fresh
processes; this process never initialises CUDA. A worker that dies mid-run (killed, out of
memory, a crashed driver) fails that attempt of every run of its batch with dask's KilledWorker:
the scheduler is told not to retry tasks itself, the manager's retry limit decides.
"""

from __future__ import annotations

import logging
import uuid
from collections import deque
from typing import Callable

from .task import DEVICE_VARIABLE, Checkpointing, TaskResult, describe_error, run_batch

#: A batch of runs: (run id, config JSON) pairs.
Batch = list[tuple[str, str]]


class LocalExecutor:
    """Runs one batch at a time, in this process, on ``device`` (None: the first GPU if any, else the CPU)."""

    def __init__(self, device: str | None = None, task: Callable[..., list[TaskResult]] = run_batch):
        self.device, self.task = device, task
        self.queue: deque[tuple[Batch, Checkpointing | None]] = deque()

    def capacity(self) -> int:
        return 1

    def submit_batch(self, items: Batch, checkpoint: Checkpointing | None = None) -> None:
        self.queue.append((list(items), checkpoint))

    def wait(self, timeout: float) -> list[TaskResult]:
        """Runs the next queued batch to its end (``timeout`` does not apply in-process)."""
        if not self.queue:
            return []
        items, checkpoint = self.queue.popleft()
        return self.task(items, self.device, checkpoint)

    def close(self) -> None:
        self.queue.clear()


def local_cluster(gpus: list[str], cpu_workers: int):
    """A SpecCluster with one single-threaded worker process per GPU id in ``gpus`` and ``cpu_workers`` CPU workers."""
    import dask
    import psutil
    from distributed import Nanny, Scheduler, SpecCluster

    count = len(gpus) + cpu_workers
    if count < 1:
        raise ValueError("a local dask cluster needs at least one GPU (--gpus) or CPU worker (--workers)")
    memory = psutil.virtual_memory().total // count

    def worker(env: dict[str, str]) -> dict:
        return {"cls": Nanny, "options": {"nthreads": 1, "memory_limit": memory, "env": env,
                                          "silence_logs": logging.ERROR}}

    workers = {f"gpu-{g}": worker({"CUDA_VISIBLE_DEVICES": g, DEVICE_VARIABLE: "cuda:0"}) for g in gpus}
    workers.update({f"cpu-{k}": worker({"CUDA_VISIBLE_DEVICES": "", DEVICE_VARIABLE: "cpu"}) for k in range(cpu_workers)})
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        return SpecCluster(workers=workers, scheduler={"cls": Scheduler, "options": {"dashboard_address": None}},
                           silence_logs=logging.ERROR)


class DaskExecutor:
    """Runs batches on dask.distributed workers: a local cluster (``gpus``, ``cpu_workers``) or ``scheduler``.

    Each worker runs one batch at a time; on a cluster someone else runs, start workers with
    ``--nthreads 1`` and one GPU each (docs/cluster.md). Their device comes from $PINCH_DEVICE,
    else the first GPU they see, else the CPU.
    """

    def __init__(self, *, gpus: list[str] = (), cpu_workers: int = 0, scheduler: str | None = None,
                 task: Callable[..., list[TaskResult]] = run_batch):
        from distributed import Client

        self.task = task
        self.cluster = None if scheduler else local_cluster(list(gpus), cpu_workers)
        self.client = Client(scheduler or self.cluster)
        self.futures: dict = {}

    def capacity(self) -> int:
        """Batches the workers can run at once now (at least 1, so that a cluster still starting is waited for)."""
        return max(1, sum(self.client.nthreads().values()))

    def submit_batch(self, items: Batch, checkpoint: Checkpointing | None = None) -> None:
        run_ids = [run_id for run_id, _ in items]
        key = f"pinch-{run_ids[0]}-x{len(run_ids)}-{uuid.uuid4().hex[:8]}"
        self.futures[self.client.submit(self.task, list(items), None, checkpoint, key=key, pure=False)] = run_ids

    def wait(self, timeout: float) -> list[TaskResult]:
        """The runs of the batches that finish within ``timeout`` seconds (at least one batch, unless the time runs out)."""
        from distributed import wait

        if not self.futures:
            return []
        try:
            done, _ = wait(list(self.futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        results = []
        for future in done:
            run_ids = self.futures.pop(future)
            try:
                results.extend(future.result())
            except Exception as exc:  # noqa: BLE001 - a lost worker fails the batch's attempt, not the campaign
                error = f"worker lost: {describe_error(exc)}"
                results.extend(TaskResult(run_id, error=error) for run_id in run_ids)
        return results

    def close(self) -> None:
        for future in self.futures:
            future.cancel()
        self.futures.clear()
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
