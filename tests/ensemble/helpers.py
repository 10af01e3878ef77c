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


def die_after_first_checkpoint(items: list[tuple[str, str]], device: str | None = None, checkpoint=None):
    """The first time, kills its own worker process just after the batch's first checkpoint is written
    (a node pre-empted mid-run); then, and every later time, runs the batch."""
    flag = Path(os.environ[DIE_FLAG])
    if not flag.exists():
        from solver import checkpoint as files

        write = files.write

        def write_then_die(*args, **kwargs):
            write(*args, **kwargs)
            flag.write_text("died after a checkpoint")
            os.kill(os.getpid(), signal.SIGKILL)

        files.write = write_then_die
    return run_batch(items, device, checkpoint)
