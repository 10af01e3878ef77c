"""Packing runs into batches: by batch key, within a marker budget, in campaign order."""

from __future__ import annotations

import pytest

from ensemble.batching import GPU_BATCH_MARKERS, BatchQueue, batches, default_budget, run_queue
from ensemble.estimate import MarkerCounts
from ensemble.expand import expand
from ensemble.schema import load_campaign


def queue(budget: int, sizes: dict[str, int]) -> BatchQueue[str]:
    """Items named KEY-N (their key before the dash) of ``sizes[name]`` markers."""
    return BatchQueue(budget, key=lambda item: item.split("-")[0], markers=sizes.__getitem__)


def test_packing_groups_by_key_and_keeps_each_batch_within_the_budget():
    sizes = {"a-0": 40, "b-0": 30, "a-1": 40, "a-2": 40, "b-1": 30, "a-3": 150, "a-4": 10, "c-0": 100, "b-2": 30}
    out = batches(queue(100, sizes), sizes)
    # Groups in the order of their first item, each cut in campaign order; a-3 exceeds the budget: alone.
    assert out == [["a-0", "a-1"], ["a-2"], ["a-3"], ["a-4"], ["b-0", "b-1", "b-2"], ["c-0"]]
    assert all(sum(sizes[i] for i in b) <= 100 or len(b) == 1 for b in out)
    assert batches(queue(100, sizes), sizes) == out  # deterministic
    for budget in (0, 1):  # one item per batch, in campaign order
        assert batches(queue(budget, sizes), sizes) == [[item] for item in sizes]


def test_budget_off_needs_neither_keys_nor_marker_counts():
    def unused(item):
        raise AssertionError("called")

    assert batches(BatchQueue(1, key=unused, markers=unused), ["x", "y"]) == [["x"], ["y"]]


def test_a_run_put_back_joins_the_next_batch_of_its_key():
    sizes = {"a-0": 40, "a-1": 40, "a-2": 40, "b-0": 30}
    q = queue(100, sizes)
    for item in sizes:
        q.put(item)
    assert q.take() == ["a-0", "a-1"]
    q.put("a-0")  # failed, to be retried
    assert q.take() == ["a-2", "a-0"]
    assert q.take() == ["b-0"]
    q.put("a-1")  # its key's group is gone: it comes last
    assert q.take() == ["a-1"] and not q


def test_default_budget_batches_on_gpus_only():
    assert default_budget(on_gpus=True) == GPU_BATCH_MARKERS == 4_000_000
    assert default_budget(on_gpus=False) == 0


SWEPT = """
[sweep]
base.body_force = [5.0e-3, 6.0e-3]
"""


@pytest.mark.parametrize("budget, expected", [(0, [[0], [1], [2], [3], [4], [5]]),
                                              (3 * 1134, [[0, 1, 2], [3, 4, 5]]),
                                              (2 * 1134 + 1, [[0, 1], [2], [3, 4], [5]])])
def test_campaign_runs_share_a_batch_only_where_their_batch_keys_agree(tiny, budget, expected):
    runs = expand(load_campaign(tiny(replicas=3, extra=SWEPT)))
    index = {r.id: k for k, r in enumerate(runs)}
    assert [[index[r.id] for r in b] for b in batches(run_queue(budget, MarkerCounts()), runs)] == expected


def test_an_error_that_stops_a_whole_batch_fails_each_of_its_runs_and_raises_nothing(tiny):
    from ensemble.task import run_batch

    a, b = expand(load_campaign(tiny(replicas=1, extra=SWEPT)))  # two batch keys: they cannot share a batch
    results = run_batch([("a", a.config.to_json()), ("b", b.config.to_json())], device="cpu")
    assert [r.run_id for r in results] == ["a", "b"] and all(r.dataset is None for r in results)
    assert results[0].error == results[1].error
    assert results[0].error.startswith("ValueError: BatchedSimulation: config 1 differs from config 0")
    assert all(r.summary["batch_size"] == 2 and r.summary["wall_time"] >= 0 for r in results)
    assert all("markers" not in r.summary for r in results)  # never set up: a status keeps what it had

    (bad,) = run_batch([("c", "{not json")], device="cpu")
    assert bad.error.startswith("JSONDecodeError: ")

    (one,) = run_batch([("a", a.config.to_json())], device="cpu")  # a batch of one
    assert one.error is None and one.summary["batch_size"] == 1 and one.summary["markers"] == 1134
    assert one.summary["steps"] == one.dataset.attrs["steps"] and one.summary["device"] == "cpu"
