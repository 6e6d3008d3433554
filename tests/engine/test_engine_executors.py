"""Shared task inputs: scattered to a Dask cluster once, pickled with each task elsewhere."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import warnings

import numpy as np
import pytest

from twin.process.executors import DaskExecutor, InlineExecutor
from twin.engine.sweep import Task, run_tasks


def _total(payload, data):
    return {f"sum/{payload}": float(np.sum(data)) + payload}


def _tasks(data):
    return [Task(_total, i, (f"sum/{i}",), f"task {i}", shared=(data,)) for i in range(4)]


def test_a_shared_input_reaches_every_task_inline_and_in_threads():
    data = np.arange(10.0)
    expected = {f"sum/{i}": 45.0 + i for i in range(4)}
    assert run_tasks(InlineExecutor(), _tasks(data), json_results=False) == expected
    with cf.ThreadPoolExecutor(2) as pool:
        assert run_tasks(pool, _tasks(data), json_results=False) == expected


def test_dask_scatters_a_shared_input_once_and_sends_no_large_graph():
    distributed = pytest.importorskip("distributed")
    data = np.ones(2_000_000)  # 16 MB: above Dask's 10 MB "Sending large graph" warning
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as client:
        executor = DaskExecutor(client)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            results = run_tasks(executor, _tasks(data), json_results=False)
            plain = run_tasks(client.get_executor(pure=False), _tasks(data)[:1], json_results=False)
        assert len(executor._scattered) == 1  # one upload for the four tasks
        executor.shutdown()
    assert results == {f"sum/{i}": 2e6 + i for i in range(4)}
    assert plain == {"sum/0": 2e6}
    large = [str(w.message) for w in caught if "large graph" in str(w.message)]
    assert len(large) == 1  # the plain executor's one task only: the shared input went once, ahead
