"""What libraries say while a command runs is held back, so that a failure is one line.

GLFW, Rerun and dm_control report through Python's ``warnings`` and absl
through the ``absl`` logger; on a headless machine GLFW alone prints four
lines before the command's own error. :func:`held_library_messages` collects
both for the ``with`` block: when the block ends normally they are shown
after it (nothing is lost); when it raises they are dropped and the caller's
one error line is the only output.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from typing import Iterator

LOGGERS = ("absl",)


class _Hold(logging.Handler):
    def __init__(self):
        super().__init__(logging.NOTSET)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@contextlib.contextmanager
def held_library_messages() -> Iterator[None]:
    """Hold warnings and absl records for the block (module docstring)."""
    hold = _Hold()
    loggers = [logging.getLogger(name) for name in LOGGERS]
    saved = [(lg, lg.propagate, list(lg.handlers)) for lg in loggers]
    for lg in loggers:
        lg.propagate = False
        lg.handlers = [hold]
    ok = False
    try:
        with warnings.catch_warnings(record=True) as caught:
            yield
        ok = True
    finally:
        for lg, propagate, handlers in saved:
            lg.propagate, lg.handlers = propagate, handlers
        if ok:
            for w in caught:
                warnings.showwarning(w.message, w.category, w.filename, w.lineno, w.file, w.line)
            for record in hold.records:
                logging.getLogger(record.name).handle(record)
