"""The core count, in one place: the cores this process may run on, and the worker default."""

from __future__ import annotations

import os

import pytest

from twin.errors import ParameterError
from twin.process.cores import cores, worker_count


def test_the_core_count_is_the_cores_this_process_may_run_on():
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert cores() == expected >= 1


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="no CPU affinity on this platform")
def test_a_process_held_to_one_core_counts_one(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert cores() == 1 and worker_count(None) == 1


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_a_bad_worker_count_is_refused_by_name(workers):
    with pytest.raises(ParameterError, match=r"^--workers = .*: expected a whole number of workers >= 1"):
        worker_count(workers)


def test_a_worker_count_is_taken_as_given():
    assert worker_count(1) == 1 and worker_count(7, name="workers") == 7
