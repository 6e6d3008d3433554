"""Bad logs and bad settings: one line naming the column and the row, exit 2, nothing written."""

from __future__ import annotations

import numpy as np
import pytest

from twin.calibration.log import read_log
from twin.cli import main
from twin.scenario import Scenario

N = 600  # rows of the base log (> calibration.min_samples = 500)


def _rows(n=N):
    t = np.arange(n) * 1e-3
    tau = 0.05 * np.sin(2 * np.pi * t)
    theta_d = 0.4 * (1 - np.cos(2 * np.pi * t))
    theta_l = theta_d / 4
    return [[repr(v) for v in row] for row in zip(t.tolist(), tau.tolist(), theta_d.tolist(), theta_l.tolist())]


def _write(path, rows, header="t,tau,theta_d,theta_l"):
    path.write_text(header + "\n" + "\n".join(",".join(r) for r in rows) + "\n")
    return path


def _set(rows, r, column, value):
    j = ("t", "tau", "theta_d", "theta_l").index(column)
    rows[r - 1][j] = value
    return rows


CASES = {
    "non-monotone time": (lambda: _set(_rows(), 40, "t", "0.0375"), None, ("column t row 40", "decreasing")),
    "duplicated time": (lambda: _set(_rows(), 41, "t", repr(0.039)), None, ("column t row 41", "duplicated")),
    "NaN": (lambda: _set(_rows(), 17, "theta_l", "nan"), None, ("column theta_l row 17", "finite")),
    "not a number": (lambda: _set(_rows(), 9, "tau", "abc"), None, ("column tau row 9", "a number")),
    "missing column": (lambda: [r[:3] for r in _rows()], "t,tau,theta_d", ("column theta_l", "missing")),
    "misnamed column": (_rows, "time,tau,theta_d,theta_l", ("column t", "missing", "time")),
    "too few samples": (lambda: _rows(100), None, ("100 samples", "min_samples = 500")),
    "torque beyond the limit": (lambda: _set(_rows(), 300, "tau", "0.7"), None, ("column tau row 300", "torque_limit")),
    "impossible jump": (lambda: _set(_rows(), 250, "theta_d", "5.0"), None, ("column theta_d row 250", "at most")),
    "wrong sample period": (lambda: [[repr(2e-3 * k), *r[1:]] for k, r in enumerate(_rows())], None,
                            ("column t row 2", "one control period")),
    "short row": (lambda: _rows()[:5] + [["0.005", "0.0"]] + _rows()[6:], None, ("row 6", "4 fields")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_log_is_refused_with_one_line(case, tmp_path, capsys):
    make, header, needles = CASES[case]
    log = _write(tmp_path / "log.csv", make(), header or "t,tau,theta_d,theta_l")
    out = tmp_path / "out"
    assert main(["calibrate", str(log), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_good_log_reads_back_exact_angles(tmp_path):
    log = read_log(_write(tmp_path / "log.csv", _rows()), scenario=Scenario())
    assert len(log) == N and not log.quantized
    assert log.theta_d[300] == pytest.approx(0.4 * (1 - np.cos(2 * np.pi * 0.3)))


def test_encoder_readings_are_recognized(tmp_path):
    q = Scenario().plant.encoder_resolution
    rows = _rows()
    for r in rows:
        r[2], r[3] = repr(float(np.floor(float(r[2]) / q) * q)), repr(float(np.floor(float(r[3]) / q) * q))
    assert read_log(_write(tmp_path / "log.csv", rows), scenario=Scenario()).quantized


@pytest.mark.parametrize("argv, needle", [
    (["--band", "45", "60"], "excitation.band"),  # misses the belt mode at vertex4 (39 rad/s)
    (["--amplitude", "0.6"], "excitation.amplitude"),  # beyond the 0.5 N m torque limit
    (["--duration", "-1"], "--duration"),
])
def test_excite_refuses_bad_settings(argv, needle, tmp_path, capsys):
    out = tmp_path / "ex"
    assert main(["excite", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


def test_unknown_parameter_is_refused(tmp_path, capsys):
    log = _write(tmp_path / "log.csv", _rows())
    assert main(["calibrate", str(log), "--out", str(tmp_path / "o"), "--parameters", "K_L,stiffness"]) == 2
    assert "--parameters" in capsys.readouterr().err and not (tmp_path / "o").exists()
