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


def test_fitted_values_land_where_the_scenario_writes_them():
    """A candidate written through the parameter map compiles to the same model as the scenario
    edited by hand; J_l goes into the box bound that defines the case."""
    import dataclasses

    import mujoco

    from twin.plant.builder import PARAMETER_FIELDS, build_scenario_twin
    from twin.calibration.parameters import ParameterMap

    prior = Scenario()
    names = ["K_L", "backlash", "lugre_drive.coulomb", "lugre_drive.static", "lugre_load.stribeck_velocity", "J_l"]
    pmap = ParameterMap.create(prior, case="vertex3", names=names)
    assert np.allclose(pmap.values(pmap.x0), pmap.prior_values)
    x = pmap.x0 * np.array([1.1, 0.9, 1.2, 1.3, 0.8, 1.05])
    values = dict(zip(pmap.names, pmap.values(x)))
    assert np.allclose(pmap.coordinates(pmap.values(x)), x)
    plant = prior.plant
    by_hand = dataclasses.replace(
        prior, box=dataclasses.replace(prior.box, J_l=(prior.box.J_l[0], values["J_l"])),
        plant=dataclasses.replace(
            plant, K_L=values["K_L"], backlash=values["backlash"],
            lugre_drive=dataclasses.replace(plant.lugre_drive, coulomb=values["lugre_drive.coulomb"],
                                            static=values["lugre_drive.static"]),
            lugre_load=dataclasses.replace(plant.lugre_load,
                                           stribeck_velocity=values["lugre_load.stribeck_velocity"])))
    written = pmap.scenario_at(x)
    assert written == by_hand and written.box.case("vertex3").J_l == values["J_l"]
    # the static level is the coordinate's excess over the Coulomb level
    assert values["lugre_drive.static"] == pytest.approx(
        values["lugre_drive.coulomb"] + x[3] * plant.lugre_drive.static)
    a = build_scenario_twin(written, "vertex3", scene=False).model
    b = build_scenario_twin(by_hand, "vertex3", scene=False).model
    for field in PARAMETER_FIELDS:
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    friction = mujoco.mj_name2id(a, mujoco.mjtObj.mjOBJ_ACTUATOR, "friction_drive")
    assert a.actuator_biasprm[friction][3:6].tolist() == pytest.approx(
        [values["lugre_drive.coulomb"], values["lugre_drive.static"], plant.lugre_drive.stribeck_velocity])
