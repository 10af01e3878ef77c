"""Tasks for dask workers in tests (importable by reference from the worker processes)."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from ensemble.task import run_batch

#: File whose absence makes ``die_once`` kill its worker (and create the file).
DIE_FLAG = "PINCH_TEST_DIE_FLAG"


def die_once(items: list[tuple[str, str]], device: str | None = None, checkpoint=None):
    """Kills its own worker process the first time (as the OOM killer or a crashed driver would), then runs the batch."""
    flag = Path(os.environ[DIE_FLAG])
    if not flag.exists():
        flag.write_text("died once")
        os.kill(os.getpid(), signal.SIGKILL)
    return run_batch(items, device, checkpoint)
