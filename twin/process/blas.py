"""One BLAS thread in every process of the program, whatever the environment says.

belt-twin's parallelism is its worker processes (one per core); its linear
algebra is small (7 x 7 ``expm``, 15 x 15 eigenvalues, LMIs of a dozen
15 x 15 blocks), where a BLAS thread pool costs milliseconds of hand-off per
call on busy cores instead of saving anything. And its numbers depend on the
count: a threaded BLAS rounds its sums in another order, and the refinement's
local descent carries a last-bit difference to the third digit of a matched
design (the paper's matched ``hinf``: ``W_e`` 14.8974 with one OpenBLAS thread,
14.8927 with two; its gain margin x5.77 and x5.78). :func:`one_blas_thread`
limits this process's BLAS and OpenMP pools to one thread at run time
(threadpoolctl, where numpy is already imported) and sets the variables the
worker processes read when they import numpy (``OPENBLAS_NUM_THREADS``,
``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``), over any count the user set:
importing ``twin`` calls it, so a command, a script's library call and every
worker compute with one thread, the numbers the docs quote.
"""

from __future__ import annotations

import os
import sys
from collections.abc import MutableMapping

#: The variables a BLAS or OpenMP runtime reads for its thread count.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def other_count_set(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether a thread count other than one is set (any of :data:`THREAD_VARIABLES`, non-empty)."""
    return any(environ.get(v, "").strip() not in ("", "1") for v in THREAD_VARIABLES)


def one_blas_thread(environ: MutableMapping[str, str] = os.environ) -> bool:
    """One thread for this process's pools and the workers'; ``True`` when it replaced another count the user set."""
    replaced = other_count_set(environ)
    for v in THREAD_VARIABLES:
        environ[v] = "1"
    if "numpy" in sys.modules:  # its BLAS loaded with another count; else it reads the variables when it loads
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1)
    return replaced
