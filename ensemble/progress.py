"""Campaign progress: a live bar on a terminal, plain periodic lines in a log.

On a TTY the bar is redrawn in place (``\\r``) at every update; elsewhere a line is printed when
the counts change, at most every ``interval`` seconds, and always at the end. The ETA assumes the
remaining runs take as long, per run, as those finished by this manager so far.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

BAR_WIDTH = 24


def clock(seconds: float) -> str:
    """H:MM:SS."""
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """Reports runs done / failed / running of ``total``; ``already`` were done before this manager started."""

    def __init__(self, total: int, already: int = 0, stream: TextIO | None = None, interval: float = 30.0,
                 tty: bool | None = None):
        self.total, self.already = total, already
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.interval = interval
        self.start = time.monotonic()
        self.counts = (already, 0, 0)
        self._printed_counts: tuple | None = None
        self._printed_at = -float("inf")

    def line(self) -> str:
        done, failed, running = self.counts
        finished_here = done - self.already + failed
        elapsed = time.monotonic() - self.start
        left = self.total - done - failed
        eta = clock(elapsed / finished_here * left) if finished_here and left else ("0:00:00" if not left else "?")
        text = f"{done}/{self.total} done, {failed} failed, {running} running, {clock(elapsed)} elapsed, ETA {eta}"
        if not self.tty:
            return text
        filled = round(BAR_WIDTH * (done + failed) / self.total) if self.total else BAR_WIDTH
        return f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {text}"

    def update(self, done: int, failed: int, running: int) -> None:
        self.counts = (done, failed, running)
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line() + "\033[K")
            self.stream.flush()
        elif self.counts != self._printed_counts and now - self._printed_at >= self.interval:
            self._emit(now)

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\r" + self.line() + "\033[K\n")
            self.stream.flush()
        elif self.counts != self._printed_counts:
            self._emit(time.monotonic())

    def _emit(self, now: float) -> None:
        print(self.line(), file=self.stream, flush=True)
        self._printed_counts, self._printed_at = self.counts, now
