"""Worker processes for the local pool: no re-import of ``__main__``, no life after the parent.

multiprocessing's ``forkserver`` (and ``spawn``) start method runs the
parent's ``__main__`` module again in every worker (as ``__mp_main__``) so
that functions defined there can be unpickled. A plain script or ``python -``
that calls :func:`twin.validation.run.validate` without an
``if __name__ == "__main__":`` guard then starts the validation again inside
each worker (``RuntimeError: An attempt has been made to start a new process
before the current process has finished its bootstrapping phase``); from
standard input the file does not even exist. The tasks of this project live
in importable modules (:mod:`twin.validation.tasks`), so the workers of
:func:`worker_context` do not import ``__main__`` at all: a library call
works from a script, ``python -`` and a notebook alike.

:func:`watch_parent` (called in each worker at start) ends the worker when
the process that made the pool is gone, SIGKILL included: without it the
workers of a killed parent wait on their task queue forever.
"""

from __future__ import annotations

import io
import multiprocessing
import multiprocessing.context
import os
import threading
from multiprocessing import popen_forkserver, reduction, spawn, util
from multiprocessing.connection import wait

#: Preparation entries that make a child run the parent's ``__main__`` again.
_MAIN_KEYS = ("init_main_from_path", "init_main_from_name")


class _Popen(popen_forkserver.Popen):
    """``forkserver`` launch without the parent's ``__main__`` (CPython 3.11-3.13 ``_launch``)."""

    def _launch(self, process_obj):
        prep_data = spawn.get_preparation_data(process_obj._name)
        for key in _MAIN_KEYS:
            prep_data.pop(key, None)
        buf = io.BytesIO()
        multiprocessing.context.set_spawning_popen(self)
        try:
            reduction.dump(prep_data, buf)
            reduction.dump(process_obj, buf)
        finally:
            multiprocessing.context.set_spawning_popen(None)
        self.sentinel, w = popen_forkserver.forkserver.connect_to_new_process(self._fds)
        _parent_w = os.dup(w)  # the child's sentinel of this process (see watch_parent)
        self.finalizer = util.Finalize(self, util.close_fds, (_parent_w, self.sentinel))
        with open(w, "wb", closefd=True) as f:
            f.write(buf.getbuffer())
        self.pid = popen_forkserver.forkserver.read_signed(self.sentinel)


class _Process(multiprocessing.context.ForkServerProcess):
    @staticmethod
    def _Popen(process_obj):
        return _Popen(process_obj)


class _Context(multiprocessing.context.ForkServerContext):
    Process = _Process


def worker_context() -> multiprocessing.context.BaseContext:
    """A ``forkserver`` context whose processes do not import the parent's ``__main__``."""
    return _Context()


def watch_parent() -> None:
    """In a worker: end this process (exit code 1) as soon as its parent has ended.

    The parent's sentinel (``multiprocessing.parent_process().sentinel``, a
    pipe the parent holds open) becomes readable when the parent dies; a
    daemon thread waits on it.
    """
    parent = multiprocessing.parent_process()
    if parent is None or parent.sentinel is None:
        return

    def watch():
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="belt-twin-parent-watch", daemon=True).start()
