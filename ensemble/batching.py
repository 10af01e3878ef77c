"""Groups runs into batches: runs that one worker advances together in one ``solver.BatchedSimulation``.

Runs may share a batch when their configs have the same ``solver.batch_key`` (they differ only in
their bodies and seed). Each group is cut, in campaign order, into batches whose total marker
count stays within a budget; a run larger than the budget is a batch of its own, and a budget of
0 or 1 gives one run per batch. Groups come in the order of their first run, so the batches of a
campaign are the same on every ``pinch run`` that has the same runs to do.

The budget's default is GPU_BATCH_MARKERS on GPUs and one run per batch elsewhere (docs/campaigns.md,
"Batches").
"""

from __future__ import annotations

from collections import OrderedDict, deque
from typing import TYPE_CHECKING, Callable, Generic, Iterable, TypeVar

if TYPE_CHECKING:
    from solver import SimulationConfig

    from .expand import Run

#: Markers per batch on a GPU: enough to fill an H100, about 0.9 GB of device memory (~220 bytes a marker).
GPU_BATCH_MARKERS = 4_000_000

Item = TypeVar("Item")


def default_budget(on_gpus: bool) -> int:
    """GPU_BATCH_MARKERS on GPUs; else 0, one run per batch (a CPU gains nothing from batching)."""
    return GPU_BATCH_MARKERS if on_gpus else 0


class BatchQueue(Generic[Item]):
    """Items waiting to run, taken out a batch at a time.

    ``key(item)``: items with equal keys may share a batch; ``markers(item)``: its marker count. With
    a budget of 0 or 1 neither is called. An item put back (a retry) joins the next batch of its key.
    """

    def __init__(self, budget: int, key: Callable[[Item], str], markers: Callable[[Item], int]):
        self.budget, self.key, self.markers = budget, key, markers
        self.groups: OrderedDict[str, deque[Item]] = OrderedDict()
        self.single: deque[Item] = deque()

    def put(self, item: Item) -> None:
        if self.budget <= 1:
            self.single.append(item)
        else:
            self.groups.setdefault(self.key(item), deque()).append(item)

    def take(self) -> list[Item]:
        """The next batch: the first waiting group's items, in order, while their markers fit the budget."""
        if self.budget <= 1:
            return [self.single.popleft()]
        key, group = next(iter(self.groups.items()))
        batch, total = [], 0
        while group:
            markers = self.markers(group[0])
            if batch and total + markers > self.budget:
                break
            total += markers
            batch.append(group.popleft())
        if not group:
            del self.groups[key]
        return batch

    def __bool__(self) -> bool:
        return bool(self.single or self.groups)

    def __len__(self) -> int:
        """Items waiting."""
        return len(self.single) + sum(len(group) for group in self.groups.values())


def batches(queue: BatchQueue[Item], items: Iterable[Item]) -> list[list[Item]]:
    """``items`` put into ``queue`` in order, then every batch it hands out, in order."""
    for item in items:
        queue.put(item)
    out = []
    while queue:
        out.append(queue.take())
    return out


def run_queue(budget: int, markers: Callable[["SimulationConfig"], int]) -> BatchQueue["Run"]:
    """A BatchQueue of campaign runs: keyed by ``solver.batch_key``, sized by ``markers(run.config)``."""
    from solver import batch_key

    return BatchQueue(budget, key=lambda run: batch_key(run.config), markers=lambda run: markers(run.config))
