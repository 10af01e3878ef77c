"""Per-replica sums over many markers without every marker adding to the same few addresses.

A kernel that atomically adds each of a replica's N markers' values to one entry serialises the
N adds on that address: on an H100 the 1.76e6 fluid markers of two a = 5 dx spheres, two float64
adds each into two replicas' two sums, took the step from 6.6 ms to 12.0 ms when the flow rate was
held (single_sphere:gpu_finer_steady, 2026-12-22); with the slots, 6.0 ms against 11.35 before on an
H200, the unheld step being 5.6 (reports/benchmarks/h200_courant_and_flow_rate_slots.json). Marker i
adds instead to slot i mod REDUCTION_SLOTS of its replica's row of ``partial`` (a warp's 32 lanes to 32 addresses, each slot
receiving N / REDUCTION_SLOTS adds), and ``sum_slots`` then adds the slots up, one thread per replica
and column. The sum is the same up to the order of float64 additions, which atomics leave open anyway.
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

#: Slots per replica and column that the adds are spread over: enough that a slot's adds no
#: longer queue behind each other, few enough that one thread adds them up in a loop.
REDUCTION_SLOTS = 256


@wp.func
def slot_of(i: int):
    """The slot of ``partial`` that element i adds to."""
    return i % REDUCTION_SLOTS


@wp.kernel
def sum_slots(partial: wp.array3d(dtype=wp.float64), sums: wp.array2d(dtype=wp.float64)):
    """sums[r, c] = the sum over slots s of partial[r, s, c] (launched over (replicas, columns))."""
    r, c = wp.tid()
    total = wp.float64(0.0)
    for s in range(partial.shape[1]):
        total += partial[r, s, c]
    sums[r, c] = total


class SlotSums:
    """Per-replica float64 sums over ``columns`` values: ``partial`` (replicas, REDUCTION_SLOTS, columns), which the
    adding kernels write through ``slot_of``, and ``sums`` (replicas, columns), their totals."""

    def __init__(self, replicas: int, columns: int, device):
        self.device = device
        self.partial = wp.zeros((replicas, REDUCTION_SLOTS, columns), dtype=wp.float64, device=device)
        self.sums = wp.zeros((replicas, columns), dtype=wp.float64, device=device)

    def reset(self) -> None:
        """Zeroes the slots before the adding kernels run."""
        self.partial.zero_()

    def total(self) -> wp.array:
        """Adds the slots up into ``sums`` and returns it."""
        wp.launch(sum_slots, dim=self.sums.shape, device=self.device, inputs=[self.partial, self.sums])
        return self.sums
