"""Run a list of tasks on an executor, persist what finishes, return the results in order.

A :class:`Task` is a picklable payload and a module-level function that turns
it into a ``{key: result}`` dict. :func:`run_tasks` skips every task whose
keys are all in the checkpoint, submits the others, appends each finished
result to the checkpoint as it arrives (any order) and returns every key's
result in the order of the tasks: the outcome is the same whatever the
executor, the number of workers or the order of completion.

With ``json_results`` each result is passed through a JSON round trip before
it is used, so a result computed now and one read back from a checkpoint are
the same object (floats round-trip exactly).
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from twin.process.progress import Progress
from twin.engine.checkpoint import Checkpoint
from twin.process.executors import Shared, unshared


@dataclass(frozen=True, eq=False)
class Task:
    """``fn(payload, *shared) -> {key: result}`` for the ``keys`` it produces; ``what`` for the progress line.

    ``shared`` holds large inputs that several tasks use (the same objects):
    an executor that can keep data on its workers sends each of them once
    (:class:`twin.process.executors.Shared`).
    """

    fn: Callable[..., Mapping[str, Any]]
    payload: Any
    keys: tuple[str, ...]
    what: str
    shared: tuple = ()


@dataclass
class SweepCounts:
    """How many results were computed and how many were read back from the checkpoint."""

    computed: int = 0
    resumed: int = 0
    keys_resumed: list[str] = field(default_factory=list)


def timed_call(fn: Callable[..., Mapping[str, Any]], payload: Any, *shared) -> tuple[Mapping[str, Any], float]:
    """``(fn(payload, *shared), seconds)``, the seconds measured where the task runs (a worker's own time)."""
    start = time.perf_counter()
    out = fn(payload, *map(unshared, shared))
    return out, time.perf_counter() - start


def _normalized(result):
    return json.loads(json.dumps(result, allow_nan=False))


def run_tasks(executor: cf.Executor, tasks: Sequence[Task], *, checkpoint: Checkpoint | None = None,
              stored: Mapping[str, Any] | None = None, progress: Progress | None = None,
              counts: SweepCounts | None = None, json_results: bool = True) -> dict[str, Any]:
    """Every key's result, in task order (module docstring).

    Parameters
    ----------
    executor
        Where the tasks run.
    tasks
        The tasks; their keys must be distinct.
    checkpoint
        Where finished results are appended (``None``: nowhere).
    stored
        Results already known (read from the checkpoint): their tasks are skipped.
    progress
        One line per finished task, with the time the task took on its worker;
        the tasks skipped (resumed) are counted in one line.
    counts
        Updated with the computed and resumed results.
    json_results
        Results are JSON data (checkpointable); ``False`` for any picklable result
        (never checkpointed).

    Raises
    ------
    Exception
        Whatever a task raised (a bug, not a divergence: a diverging run is a
        result). The tasks not yet started are cancelled first.
    """
    stored = dict(stored or {})
    counts = counts if counts is not None else SweepCounts()
    results: dict[str, Any] = {}
    pending = []
    for task in tasks:
        if json_results and task.keys and all(k in stored for k in task.keys):
            for k in task.keys:
                results[k] = stored[k]
            counts.resumed += len(task.keys)
            counts.keys_resumed.extend(task.keys)
        else:
            pending.append(task)
    if progress is not None and len(pending) < len(tasks):
        progress.skip(len(tasks) - len(pending), tasks[0].what.split(":")[0])
    futures = {executor.submit(timed_call, task.fn, task.payload, *map(Shared, task.shared)): task
               for task in pending}
    try:
        for future in cf.as_completed(futures):
            task = futures[future]
            out, seconds = future.result()
            for k in task.keys:
                value = _normalized(out[k]) if json_results else out[k]
                results[k] = value
                if checkpoint is not None and json_results:
                    checkpoint.append(k, value)
            counts.computed += len(task.keys)
            if progress is not None:
                progress.step(task.what, seconds=seconds)
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return {k: results[k] for task in tasks for k in task.keys}
