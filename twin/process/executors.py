"""Where the validation's tasks run: any :class:`concurrent.futures.Executor`.

- ``local`` (default): a :class:`~concurrent.futures.ProcessPoolExecutor`
  with one worker process per core (:func:`twin.process.cores.cores`), or ``workers``;
  processes are started by multiprocessing's ``forkserver`` (never a fork of
  the calling process, which may hold MuJoCo, Rerun or BLAS threads), whose
  server imports the caller's task modules once (``preload``), so that a pool
  starts in milliseconds after the first; the workers do not re-import
  ``__main__`` (a plain script works) and end with their parent
  (:mod:`twin.process.workers`).
- ``dask``: a Dask distributed cluster through ``Client.get_executor()``:
  the scheduler at ``scheduler`` (``tcp://host:8786``), or, without one, a
  :class:`distributed.LocalCluster` of ``workers`` single-threaded worker
  processes on the loopback interface and without its dashboard.
- :class:`InlineExecutor`: every task in the calling process, at submission
  (for measurements and library use; not offered on the command line).

Results do not depend on the executor: every task is a pure function of its
payload, and the caller orders the results by key (:mod:`twin.engine.sweep`).

Large inputs that many tasks share (the budget's reference runs) are passed
wrapped in :class:`Shared`: on Dask they are scattered to the cluster once
and every task gets a reference to them (no "Sending large graph" per task);
the process pool pickles them with each task, as it must.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import enum
import logging
import signal
import tempfile
from dataclasses import dataclass
from collections.abc import Sequence
from typing import Any, Iterator

from controllers.registry import adopt, runtime_kinds
from twin.errors import ParameterError
from twin.process.cores import worker_count
from twin.process.workers import watch_parent, worker_context

DASK_CONNECT_TIMEOUT = "10s"


class ExecutorKind(enum.StrEnum):
    """The executors ``belt-twin validate --executor`` offers."""

    LOCAL = "local"
    DASK = "dask"


@dataclass(frozen=True, eq=False)
class Shared:
    """An argument of a task that other tasks share: sent once where the executor can keep it."""

    value: Any


def unshared(arg):
    """The value of a :class:`Shared` argument (as the task receives it), any other argument as it is."""
    return arg.value if isinstance(arg, Shared) else arg


class DaskExecutor(cf.Executor):
    """A Dask client's executor whose :class:`Shared` arguments are scattered to the cluster once.

    Each shared value (by identity) becomes one future on the cluster; the
    tasks are submitted with that future, which Dask resolves to the value
    on the worker.
    """

    def __init__(self, client):
        self._client = client
        self._executor = client.get_executor(pure=False)
        self._scattered: dict[int, tuple[Any, Any]] = {}  # id -> (the value, kept alive; its future)

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        return self._executor.submit(fn, *(self._share(a) if isinstance(a, Shared) else a for a in args),
                                     **kwargs)

    def _share(self, arg: Shared):
        key = id(arg.value)
        if key not in self._scattered:
            [future] = self._client.scatter([arg.value], hash=False)
            self._scattered[key] = (arg.value, future)
        return self._scattered[key][1]

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._executor.shutdown(wait=wait)
        self._scattered.clear()


class InlineExecutor(cf.Executor):
    """Runs each task in the calling process when it is submitted."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 (handed to the caller through the future)
            if isinstance(err, (KeyboardInterrupt, SystemExit)):
                raise
            future.set_exception(err)
        return future


def executor_kind(name: str) -> ExecutorKind:
    """The :class:`ExecutorKind` called ``name``; :class:`ParameterError` otherwise."""
    try:
        return ExecutorKind(name)
    except ValueError:
        raise ParameterError("--executor", name, "one of " + ", ".join(k.value for k in ExecutorKind)) from None


def check_executor(kind: ExecutorKind | str, *, workers: int | None, scheduler: str | None) -> ExecutorKind:
    """Refuse bad executor arguments before any work (:class:`ParameterError`); the kind."""
    kind = executor_kind(kind) if not isinstance(kind, ExecutorKind) else kind
    worker_count(workers)
    if kind is ExecutorKind.LOCAL and scheduler is not None:
        raise ParameterError("--scheduler", scheduler, "no scheduler with --executor local (use --executor dask)")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise ParameterError("--scheduler", scheduler, "a Dask scheduler address such as tcp://host:8786")
    if scheduler is not None:  # reached once before any work, so that an unreachable one costs no design
        with _dask_client(scheduler, workers or 1):
            pass
    return kind


@contextlib.contextmanager
def open_executor(kind: ExecutorKind | str = ExecutorKind.LOCAL, *, workers: int | None = None,
                  scheduler: str | None = None, preload: Sequence[str] = ()) -> Iterator[cf.Executor]:
    """An executor of ``kind`` for the ``with`` block; shut down (and its cluster closed) after.

    Parameters
    ----------
    kind
        ``local`` or ``dask``.
    workers
        Worker processes (local pool or local Dask cluster); every core by default.
    scheduler
        Address of a running Dask scheduler (``dask`` only).
    preload
        Modules the local pool's forkserver imports once, before it forks any worker
        (the task modules: ``twin.validation.tasks``); the server keeps the list it
        started with, so a caller passes the same list every time.

    Raises
    ------
    ParameterError
        ``--executor``, ``--workers``, ``--scheduler``: an unknown kind, a bad
        count, a scheduler with the local executor, or an unreachable scheduler.
    """
    kind = check_executor(kind, workers=workers, scheduler=scheduler)
    n = worker_count(workers)
    if kind is ExecutorKind.LOCAL:
        context = worker_context()
        context.set_forkserver_preload(list(preload))
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=context, initializer=_worker_init,
                                      initargs=(runtime_kinds(),))
        try:
            yield pool
        except BaseException:
            _stop_now(pool)
            raise
        pool.shutdown(wait=True)
        return
    with _dask_client(scheduler, n) as client:
        executor = DaskExecutor(client)
        try:
            yield executor
        finally:
            executor.shutdown(wait=False)


def _worker_init(kinds=()) -> None:
    """A worker leaves Ctrl-C and SIGTERM (to the whole process group, as a service manager
    sends it) to the parent, which stops the pool (no traceback per worker, no broken pool
    racing the parent's own interrupt), and ends when its parent has ended (SIGKILL included).
    It knows the controllers the parent registered at run time (``kinds``, :func:`controllers.registry.adopt`)."""
    adopt(kinds)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    watch_parent()


def _stop_now(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the pool's worker processes (ours) without waiting.

    ``concurrent.futures`` has no public way to stop running tasks before
    Python 3.14 (``terminate_workers``); the pool's own process table is used.
    """
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.kill()  # the workers ignore SIGTERM (_worker_init) and hold no file of ours
    for p in processes:
        p.join(timeout=10)


@contextlib.contextmanager
def _dask_client(scheduler: str | None, workers: int):
    from distributed import Client, LocalCluster  # only when asked for: it starts threads

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise ParameterError("--scheduler", scheduler, f"a reachable Dask scheduler ({err})") from None
        try:
            yield client
        finally:
            client.close()
        return
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.ERROR)  # the cluster's start and stop chatter (INFO) is not the user's business
    scratch = tempfile.TemporaryDirectory(prefix="belt-twin-dask-")  # the workers' spill folder, removed after
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR, local_directory=scratch.name)
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            logger.setLevel(logging.CRITICAL)  # closing comms while workers retire logs benign errors
            cluster.close()
    finally:
        logger.setLevel(level)
        scratch.cleanup()
