"""One BLAS thread in every process of the program: importing ``twin`` sets it, over any count the user set."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from twin.process.blas import THREAD_VARIABLES, one_blas_thread

_PROBE = """
import json, os
import numpy  # imported first, as in a script or a notebook
from threadpoolctl import threadpool_info
def threads():
    return max((p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"), default=None)
before = threads()
import twin  # the library's import sets it
after_import = threads()
from twin.process.blas import one_blas_thread
print(json.dumps({"before": before, "after_import": after_import, "replaced": one_blas_thread(),
                  "after": threads(), "env": {v: os.environ.get(v) for v in %r}}))
""" % (THREAD_VARIABLES,)


def _probe(**env_overrides) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    env.update(env_overrides)
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120,
                         check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_importing_twin_sets_one_thread_in_this_process_and_for_the_workers():
    r = _probe()
    assert r["after_import"] == 1 and r["after"] == 1 and r["replaced"] is False
    assert r["env"] == {v: "1" for v in THREAD_VARIABLES}  # what a worker reads when it imports numpy
    if (os.cpu_count() or 1) > 1:
        assert r["before"] > 1  # numpy's default pool: the limit changed something


def test_a_count_the_user_set_is_replaced_by_one():
    """A matched design moves in its third digit between one and two OpenBLAS threads (twin.process.blas):
    the program computes with one whatever the environment says."""
    r = _probe(OPENBLAS_NUM_THREADS="2")
    if (os.cpu_count() or 1) > 1:
        assert r["before"] == 2  # the user's count took effect until twin was imported
    assert r["after_import"] == 1 and r["env"] == {v: "1" for v in THREAD_VARIABLES}
    env = {"MKL_NUM_THREADS": " 3 "}
    assert one_blas_thread(env) is True and env == {v: "1" for v in THREAD_VARIABLES}
    env = {"OPENBLAS_NUM_THREADS": "1"}
    assert one_blas_thread(env) is False  # one already: nothing replaced


def test_imported_before_numpy_the_variables_set_the_count_numpy_loads_with():
    code = ("import sys, twin; assert 'numpy' not in sys.modules; import numpy; "
            "from threadpoolctl import threadpool_info; "
            "print(max(p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'))")
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120,
                         check=True).stdout
    assert out.split() == ["1"]
