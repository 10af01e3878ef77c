"""The manager lock: one ``pinch run`` at a time drives a campaign directory.

The lock is an advisory ``flock`` on ``<campaign dir>/manager.lock``, which the kernel drops when
its holder dies, however it dies. The file records who holds it (pid, host, start time): a
second manager reads it for its refusal, and a manager that finds the file filled in but not
locked knows the previous one died without releasing it (a stale lock) and takes over.
The file is emptied, never deleted, on release (deleting it would let two managers lock two
different files of the same name).
"""

from __future__ import annotations

import fcntl
import json
import os
import platform
from datetime import datetime, timezone
from pathlib import Path

LOCK_NAME = "manager.lock"


class LockHeld(RuntimeError):
    """Another manager drives the campaign directory."""


class ManagerLock:
    """Context manager holding the lock of ``directory``; ``stale`` describes a dead previous holder, if any."""

    def __init__(self, directory: Path):
        self.path = Path(directory) / LOCK_NAME
        self.stale: str | None = None
        self._fd: int | None = None

    def __enter__(self) -> "ManagerLock":
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _describe(_read(fd))
            os.close(fd)
            raise LockHeld(f"{self.path.parent} is being driven by another pinch manager ({holder}); "
                           f"wait for it to finish or stop it, then run again (a finished or killed manager "
                           f"releases the lock by itself)") from None
        previous = _read(fd)
        if previous:
            self.stale = _describe(previous)
        record = {"pid": os.getpid(), "host": platform.node(), "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(record).encode(), 0)
        os.fsync(fd)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def _read(fd: int) -> str:
    return os.pread(fd, 4096, 0).decode("utf-8", errors="replace").strip()


def _describe(content: str) -> str:
    try:
        r = json.loads(content)
        return f"pid {r['pid']} on host {r['host']}, started {r['started']}"
    except (ValueError, KeyError, TypeError):
        return "holder unknown"
