"""The trajectory CSV contract: exact columns, in order, read back bit for bit."""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from twin.errors import ParameterError
from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory, read_trajectory

DESIGN_COLUMNS = ("t, ref, theta_d, theta_l, omega_d, omega_l, tau, "
                  "backlash_angle, friction_d, friction_l")  # docs/run-folder.md, verbatim


def _random_trajectory(n: int, seed: int) -> Trajectory:
    rng = np.random.default_rng(seed)
    data = rng.standard_normal((n, len(TRAJECTORY_COLUMNS))) * 10.0 ** rng.integers(-12, 12, (n, 10))
    data[:, 0] = np.cumsum(rng.uniform(1e-4, 1e-3, n))
    return Trajectory.from_array(data)


def test_columns_are_the_design_contract_and_the_dataclass_fields():
    assert TRAJECTORY_COLUMNS == tuple(DESIGN_COLUMNS.split(", "))
    assert tuple(f.name for f in dataclasses.fields(Trajectory)) == TRAJECTORY_COLUMNS


def test_csv_has_the_header_and_reads_back_bit_for_bit(tmp_path):
    tr = _random_trajectory(500, seed=3)
    path = tmp_path / "hinf__reduced__nominal.csv"
    tr.write_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(TRAJECTORY_COLUMNS)
    assert len(lines) == 1 + len(tr)
    back = read_trajectory(path)
    assert back.equals(tr)
    for name in TRAJECTORY_COLUMNS:
        assert np.array_equal(getattr(back, name).view(np.int64), getattr(tr, name).view(np.int64))
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left


@settings(max_examples=40, deadline=None, database=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
                min_size=9, max_size=9))
def test_any_double_round_trips(values):
    tr = Trajectory([0.0], *([v] for v in values))  # one sample: t = 0 and nine arbitrary doubles
    with tempfile.TemporaryDirectory() as tmp:  # hypothesis examples share no tmp_path
        path = Path(tmp) / "x.csv"
        tr.write_csv(path)
        back = read_trajectory(path)
    assert back.equals(tr)
    assert tr.finite() == all(math.isfinite(v) for v in values)


def test_arrays_are_read_only_copies():
    t = np.array([0.0, 1.0])
    tr = Trajectory(t, *([np.zeros(2)] * 9))
    t[1] = 5.0
    assert tr.t[1] == 1.0
    with pytest.raises(ValueError):
        tr.theta_l[0] = 1.0


def test_columns_and_array_views_agree():
    tr = _random_trajectory(20, seed=1)
    assert list(tr.columns()) == list(TRAJECTORY_COLUMNS)
    assert Trajectory.from_columns(tr.columns()).equals(tr)
    assert tr.as_array().shape == (20, 10)
    assert np.array_equal(tr.as_array()[:, TRAJECTORY_COLUMNS.index("tau")], tr.tau)


@pytest.mark.parametrize("make, name", [
    (lambda: Trajectory([0.0, 1.0], *([np.zeros(2)] * 8), np.zeros(3)), "friction_l"),
    (lambda: Trajectory([0.0, 0.0], *([np.zeros(2)] * 9)), "t"),
    (lambda: Trajectory([], *([[]] * 9)), "t"),
    (lambda: Trajectory(np.zeros((2, 2)), *([np.zeros(2)] * 9)), "t"),
    (lambda: Trajectory.from_columns({"t": [0.0]}), "columns"),
])
def test_bad_columns_name_the_parameter(make, name):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.name == name


@pytest.mark.parametrize("text", [
    "",
    "t,ref,theta_d,theta_l,omega_d,omega_l,tau,backlash_angle,friction_d\n0,0,0,0,0,0,0,0,0\n",
    "ref,t,theta_d,theta_l,omega_d,omega_l,tau,backlash_angle,friction_d,friction_l\n0,0,0,0,0,0,0,0,0,0\n",
    ",".join(TRAJECTORY_COLUMNS) + "\n",
    ",".join(TRAJECTORY_COLUMNS) + "\n0,0,0,0,0,0,0,0,0\n",
    ",".join(TRAJECTORY_COLUMNS) + "\n0,0,0,0,0,0,0,0,0,x\n",
    ",".join(TRAJECTORY_COLUMNS) + "\n1,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0\n",
])
def test_malformed_csv_is_refused_naming_the_file(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        read_trajectory(path)
    assert info.value.name == "trajectory" and info.value.value == str(path)


def test_missing_file_and_missing_folder(tmp_path):
    with pytest.raises(ParameterError):
        read_trajectory(tmp_path / "none.csv")
    with pytest.raises(FileNotFoundError):
        _random_trajectory(3, seed=0).write_csv(tmp_path / "no" / "x.csv")
    assert list(tmp_path.iterdir()) == []
