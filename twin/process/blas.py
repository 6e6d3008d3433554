"""One BLAS thread per process, set by the program unless the user set it.

belt-twin's parallelism is its worker processes (one per core); its linear
algebra is small (7 x 7 ``expm``, 15 x 15 eigenvalues, LMIs of a dozen
15 x 15 blocks), where a BLAS thread pool costs milliseconds of hand-off per
call on busy cores instead of saving anything. :func:`one_blas_thread` limits
this process's BLAS and OpenMP pools to one thread at run time (threadpoolctl:
numpy is already imported when a command starts) and sets the environment
variables the worker processes read when they import numpy. A variable the
user set (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``)
wins, in this process and in the workers: the program sets none of them then.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping

#: The variables a BLAS or OpenMP runtime reads for its thread count.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def user_set(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether the user chose a thread count (any of :data:`THREAD_VARIABLES` set and non-empty)."""
    return any(environ.get(v, "").strip() for v in THREAD_VARIABLES)


def one_blas_thread(environ: MutableMapping[str, str] = os.environ) -> bool:
    """One thread for this process's pools and the workers' (``True``), unless the user set a count (``False``)."""
    if user_set(environ):
        return False
    for v in THREAD_VARIABLES:
        environ[v] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    return True
