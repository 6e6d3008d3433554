"""One BLAS thread per process, set by the program: this process's pools and the workers' environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from twin.process.blas import THREAD_VARIABLES, one_blas_thread

_PROBE = """
import json, os
import numpy  # imported first, as when a command starts
from threadpoolctl import threadpool_info
from twin.process.blas import one_blas_thread
def threads():
    return max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"), default=None)
before = threads()
changed = one_blas_thread()
print(json.dumps({"before": before, "changed": changed, "after": threads(),
                  "env": {v: os.environ.get(v) for v in %r}}))
""" % (THREAD_VARIABLES,)


def _probe(**env_overrides) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    env.update(env_overrides)
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120,
                         check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_the_program_sets_one_thread_in_this_process_and_for_the_workers():
    r = _probe()
    assert r["changed"] is True and r["after"] == 1
    assert r["env"] == {v: "1" for v in THREAD_VARIABLES}  # what a worker reads when it imports numpy
    if (os.cpu_count() or 1) > 1:
        assert r["before"] > 1  # numpy's default pool: the limit changed something


def test_a_count_the_user_set_wins():
    r = _probe(OPENBLAS_NUM_THREADS="2")
    assert r["changed"] is False and r["env"]["OPENBLAS_NUM_THREADS"] == "2"
    assert r["env"]["OMP_NUM_THREADS"] is None  # nothing else set behind the user's back
    env = {"MKL_NUM_THREADS": " 3 "}
    assert one_blas_thread(env) is False and env == {"MKL_NUM_THREADS": " 3 "}
