"""A one-line-per-item progress display on stderr for long commands.

Each line is ``[k/n] what (seconds)``, where the seconds are the time that
item took: the caller passes them when it knows them (a task timed where it
ran, on a worker), otherwise the time since the previous line, which is the
item's own time when items run one after another. Items a run does not have
to compute (resumed from a checkpoint) are counted by :meth:`Progress.skip`,
so that the counter still ends at ``[n/n]``. Items that run in parallel are
submitted through :func:`timed`, so that each line shows its own time, not
the moment its result was collected.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def timed(fn, /, *args, **kwargs):
    """``(fn(*args, **kwargs), seconds)``, the seconds measured where it runs (a worker's own time)."""
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start


class Progress:
    """``[ k/n] what (seconds)`` lines; silent with ``enabled=False``."""

    def __init__(self, total: int, *, stream: TextIO | None = None, enabled: bool = True):
        self.total, self.done = total, 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self._start = self._last = time.perf_counter()

    def _line(self, text: str) -> None:
        if self.enabled:
            width = len(str(self.total))
            print(f"[{self.done:>{width}}/{self.total}] {text}", file=self.stream, flush=True)

    def step(self, what: str, *, seconds: float | None = None, timed: bool = True) -> None:
        """Report one finished item; ``seconds`` is its own duration (default: since the last line).

        ``timed=False``: an item that took no work of its own (a design or a run taken from an
        earlier step); its line shows no time rather than a ``(0.00 s)`` that measures nothing.
        """
        self.done += 1
        now = time.perf_counter()
        self._line(f"{what} ({now - self._last if seconds is None else seconds:.2f} s)" if timed else what)
        self._last = now

    def skip(self, count: int, what: str) -> None:
        """Count ``count`` items that need no work (resumed); one line when there are any."""
        if count > 0:
            self.done += count
            self._line(f"{what}: {count} resumed")
            self._last = time.perf_counter()

    def note(self, text: str) -> None:
        """A line that is not an item."""
        if self.enabled:
            print(text, file=self.stream, flush=True)

    def restart_clock(self) -> None:
        """Measure the next item from now (after work that is not an item)."""
        self._last = time.perf_counter()

    @property
    def elapsed(self) -> float:
        """Seconds since the display was made."""
        return time.perf_counter() - self._start
