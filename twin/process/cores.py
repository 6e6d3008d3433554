"""The core count, in one place: the cores this process may run on.

``os.sched_getaffinity`` where the platform has it (a container or ``taskset`` may
hand the process fewer cores than the machine has), ``os.cpu_count()`` elsewhere.
Every default that says "every core" (the worker pools, MuJoCo's rollout threads,
the bench's machine line and its sweep) reads :func:`cores`.
"""

from __future__ import annotations

import os

from twin.errors import ParameterError


def cores() -> int:
    """The cores this process may run on (at least 1)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


#: Most worker processes per usable core: more only adds processes and memory (each worker holds
#: its own MuJoCo model and numpy stack), never speed.
WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most worker processes a command starts: :data:`WORKERS_PER_CORE` x :func:`cores`."""
    return WORKERS_PER_CORE * cores()


def worker_count(workers: int | None, *, name: str = "--workers") -> int:
    """``workers`` worker processes, or one per core (:func:`cores`) for ``None``.

    Raises
    ------
    ParameterError
        ``name``: not a whole number from 1 to :func:`max_workers`.
    """
    if workers is None:
        return cores()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(name, workers, "a whole number of workers >= 1")
    if workers > max_workers():
        raise ParameterError(name, workers, f"at most {max_workers()} workers "
                                            f"({WORKERS_PER_CORE} x the {cores()} usable cores)")
    return workers
