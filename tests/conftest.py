"""Shared test settings: one BLAS thread, deterministic Hypothesis that writes nothing, a tmp HOME.

The suite runs in one pytest-xdist worker per core (pyproject.toml's ``addopts``;
``-n 0`` runs it in one process). Every worker, and every process a test starts
(pools, ``belt-twin`` subprocesses, the python blocks of README.md and docs/, which inherit the
environment), then gets one OpenBLAS thread (``OPENBLAS_NUM_THREADS=1``; importing ``twin`` sets it too,
over any count: twin.process.blas): the program's matrices are small (7 x 7 ``expm``,
15 x 15 eigenvalues), OpenBLAS splits none of them between threads, and with
every core already busy its idle threads' hand-off made each such call cost
milliseconds instead of microseconds (``tests/paper/test_reproduce.py``: 115 s
of wall and 78 s of CPU with the default threads, 51 s and 40 s with one, both at
load 4-6). It is set here, before anything imports numpy.

Hypothesis runs derandomized (the same examples on every run, so a failure
reproduces), without its example database and without deadlines (no timed
tests); its remaining caches go to a temporary folder, not into the working
directory.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import shutil  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="belt-twin-hypothesis-")
set_hypothesis_home_dir(_HYPOTHESIS_HOME)


def pytest_unconfigure(config):
    shutil.rmtree(_HYPOTHESIS_HOME, ignore_errors=True)

settings.register_profile(
    "belt-twin",
    database=None,
    deadline=None,
    derandomize=True,
    suppress_health_check=(HealthCheck.too_slow,),
)
settings.load_profile("belt-twin")


@pytest.fixture
def tmp_home(tmp_path, monkeypatch):
    """Point ``HOME`` (and the XDG folders) at a temporary folder for the test.

    Rerun and Mesa write caches under ``$HOME``; tests must not touch the real one.
    """
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    for var in ("XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME"):
        monkeypatch.setenv(var, str(home / var.lower()))
    return home


@pytest.fixture
def isolated(tmp_home, tmp_path, monkeypatch):
    """HOME (:func:`tmp_home`) and the working directory in empty temporary folders, no display."""
    home, cwd = tmp_home, tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.chdir(cwd)
    return home, cwd
