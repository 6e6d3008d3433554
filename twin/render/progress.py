"""Progress of a video being rendered: the callback's type and a one-line display on stderr."""

from __future__ import annotations

import math
import sys
import time
from typing import Callable, TextIO

ProgressCallback = Callable[[int, int], None]  # (frames done, frames in all)


class StderrProgress:
    """A one-line progress display: ``label: 120/301 frames (40 %)``, redrawn at most 10 times a second."""

    def __init__(self, label: str, *, stream: TextIO | None = None, interval: float = 0.1):
        self._label = label
        self._stream = sys.stderr if stream is None else stream
        self._interval = interval
        self._last = -math.inf

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - self._last < self._interval:
            return
        self._last = now
        end = "\n" if done >= total else ""
        self._stream.write(f"\r{self._label}: {done}/{total} frames ({100 * done // max(total, 1)} %)"
                           + end)
        self._stream.flush()
