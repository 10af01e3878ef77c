"""One run, as an executor's worker performs it: a config in, the dataset and a summary out.

The task never raises for a run that fails (divergence, a CUDA error, any exception): it
returns the error text, so a failure is data the manager records. The worker touches no files;
the manager writes the store. Warp is imported and initialised here, in the worker, never in
the manager (a dask worker is a fresh process: CUDA is never initialised before a fork).
"""

from __future__ import annotations

import os
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

#: Environment variable a worker process reads for its device ("cpu", "cuda:0"); unset: the solver's default.
DEVICE_VARIABLE = "PINCH_DEVICE"


@dataclass
class TaskResult:
    """What a worker returns: ``dataset`` (an xarray.Dataset) or ``error``, and the status fields it knows."""

    run_id: str
    dataset: Any = None
    error: str | None = None
    summary: dict[str, Any] = field(default_factory=dict)


def describe_error(exc: BaseException) -> str:
    """One line: the exception's type and message, and where in the code it was raised."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})" if frames else ""
    message = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {message}{where}"


def run_task(run_id: str, config_json: str, device: str | None = None) -> TaskResult:
    """Runs the SimulationConfig ``config_json`` on ``device`` (None: $PINCH_DEVICE, else the solver's default).

    The summary's wall_time [s] covers set-up and run (the dataset's own wall_time, the stepping only).
    """
    from . import provenance

    device = device or os.environ.get(DEVICE_VARIABLE) or None
    summary: dict[str, Any] = {"host": provenance.host(), "versions": provenance.versions(),
                               "git_commit": provenance.git_commit(), "device": device}
    start = time.perf_counter()
    try:
        import warp

        from solver import Simulation, SimulationConfig, SimulationDiverged

        sim = Simulation(SimulationConfig.from_json(config_json), device=device)
        summary.update(device=sim.device, device_name=warp.get_device(sim.device).name, markers=sim.marker_count)
        try:
            dataset = sim.run()
        except SimulationDiverged as exc:
            summary.update(simulated_time=exc.time, steps=exc.step, wall_time=time.perf_counter() - start)
            return TaskResult(run_id, error=f"SimulationDiverged: {exc}", summary=summary)
    except Exception as exc:  # noqa: BLE001 - any failure of a run is recorded, never raised
        summary["wall_time"] = time.perf_counter() - start
        return TaskResult(run_id, error=describe_error(exc), summary=summary)
    summary.update(wall_time=time.perf_counter() - start, simulated_time=float(dataset.time.values[-1]),
                   steps=int(dataset.attrs["steps"]))
    return TaskResult(run_id, dataset=dataset, summary=summary)
