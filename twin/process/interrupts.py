"""SIGTERM answered like SIGINT, and short stretches where neither may cut in.

Every ``belt-twin`` command runs inside :func:`signals_as_interrupt`: SIGINT
(Ctrl-C) raises :class:`KeyboardInterrupt` and SIGTERM raises
:class:`Terminated` (a ``KeyboardInterrupt``), so a killed run unwinds through
the same ``except``/``finally`` blocks as an interrupted one: partial run
folders and temporary files are removed, child processes stopped, a
validation checkpoint kept for resuming. Only the first signal raises; later
ones are ignored until the block is left, so that the cleanup they would
interrupt can finish (SIGKILL still ends the process at once).

:func:`deferred_signals` blocks SIGINT and SIGTERM for a few system calls that
must not be separated (the renames that commit a run folder); a signal that
arrives meanwhile is delivered when the block ends.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived; handled (and answered, exit code 130) like Ctrl-C."""


def signal_name(interrupt: KeyboardInterrupt) -> str:
    """``SIGTERM`` for :class:`Terminated`, else ``SIGINT``."""
    return "SIGTERM" if isinstance(interrupt, Terminated) else "SIGINT"


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def signals_as_interrupt() -> Iterator[None]:
    """SIGINT raises ``KeyboardInterrupt``, SIGTERM :class:`Terminated`, once (module docstring).

    Outside the main thread signals cannot be handled: the block runs unchanged.
    """
    if not _main_thread():
        yield
        return
    raised = []

    def handler(signum, frame):
        if raised:  # the first one is being handled: let its cleanup finish
            return
        raised.append(signum)
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    previous = {s: signal.signal(s, handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """SIGINT and SIGTERM held back for the block, then delivered to the handlers of before.

    In the main thread only (elsewhere the block runs unchanged). A signal is
    recorded, not blocked: with threads running, a blocked mask in one thread
    would not stop another thread from taking the signal.
    """
    if not _main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum, frame):
        pending.append(signum)

    previous = {s: signal.signal(s, hold) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        for s in dict.fromkeys(pending):
            signal.raise_signal(s)
