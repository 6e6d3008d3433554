"""``belt-twin calibrate`` on a log its model cannot explain: a misfit, no parameter identified, exit 1.

The machine is the twin with the bench's nine parameters moved (``synthetic.MOVES``), played the
3 s profile of tests/calibration/test_calibration.py (2.5e-4 s physics step, 0.5 count of noise); the
fit frees three of them (``K_L``, ``backlash``, ``c_l``) and leaves the other six at the prior. The best
three values then leave tens of counts of residual, and ``c_l``'s 95 % interval misses the truth: the
intervals assume the model is right, which the adequacy test refuses here.
"""

from __future__ import annotations

import contextlib
import io
import json
import tomllib

import numpy as np
import pytest

from twin.calibration import synthetic
from twin.calibration.excitation import excitation_profile
from twin.cli import main
from twin.scenario import save_scenario, scenario_from_dict

pytestmark = pytest.mark.xdist_group("misfit")

PRIOR = """
name = "misfit-test"
physics_timestep = 0.00025

[excitation]
duration = 3.0
"""
NINE = ("K_L", "c_belt", "backlash", "c_d", "c_l", "lugre_drive.coulomb", "lugre_drive.static",
        "lugre_load.coulomb", "lugre_load.static")
FITTED = ("K_L", "backlash", "c_l")


@pytest.fixture(scope="module")
def misfit(tmp_path_factory):
    """The calibration of three of the nine moved parameters, once for the module (about 15 s); ``capsys``
    is per test, so the summary is captured here."""
    root = tmp_path_factory.mktemp("misfit")
    prior = scenario_from_dict(tomllib.loads(PRIOR))
    truth = synthetic.moved_scenario(prior, {name: synthetic.MOVES[name] for name in NINE})
    profile = excitation_profile(prior.excitation, sample_time=prior.control_period,
                                 torque_limit=prior.plant.torque_limit)
    synthetic.synthetic_log(truth, profile.tau, noise_counts=0.5, seed=7, out=root / "machine.csv")
    save_scenario(prior, root / "prior.toml")
    out, printed = root / "calibrated", io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["calibrate", str(root / "machine.csv"), "--scenario", str(root / "prior.toml"),
                     "--out", str(out), "--parameters", ",".join(FITTED)])
    return {"code": code, "out": out, "printed": printed.getvalue(), "truth": truth,
            "doc": json.loads((out / "calibration.json").read_text())}


def test_a_misfit_is_reported_with_its_residual_and_floor_and_exits_1(misfit):
    assert misfit["code"] == 1
    block = misfit["doc"]["adequacy"]
    assert block["model_explains_log"] is False
    for angle in block["angles"].values():  # tens of floors, not a marginal miss
        assert angle["rms_ratio"] > 10 * block["rms_limit"] and not angle["holds"], angle
        assert angle["floor_counts"] == pytest.approx(np.sqrt(0.5**2 + 1 / 12), rel=0.1)
    worst = block["angles"]["theta_d"]
    message = (f"the model does not explain the log: residual {worst['rms_counts']:.3g} counts (theta_d) "
               f"against a floor of {worst['floor_counts']:.3g}")
    assert block["message"].startswith(message)
    lines = misfit["printed"].splitlines()
    assert lines[0].startswith("belt-twin calibrate: 3 parameters fitted") and "MISFIT" in lines[0]
    assert any(line.split()[:2] == ["FAILS", "model"] and message in line for line in lines), lines
    assert not any(line.strip().startswith("Next:") for line in lines)
    report = (misfit["out"] / "report.md").read_text()
    assert "**Misfit: the model does not explain the log**" in report and "**No parameter is identified**" in report


def test_no_parameter_of_a_misfit_is_identified_nor_written_as_a_calibration(misfit):
    doc, out = misfit["doc"], misfit["out"]
    assert set(doc["parameters"]) == set(FITTED)
    assert not any(p["identified"] for p in doc["parameters"].values())
    # what the intervals alone would have said: c_l "identified", its interval missing the truth
    c_l = doc["parameters"]["c_l"]
    assert c_l["relative_half_width"] < 0.1 and not c_l["bound_hit"]
    assert not c_l["interval_95"][0] <= misfit["truth"].plant.c_l <= c_l["interval_95"][1]
    verdicts = [line.split(None, 2) for line in misfit["printed"].splitlines() if line.startswith("  ")]
    for name in FITTED:
        line = next(v for v in verdicts if len(v) == 3 and v[1] == f"plant.{name}")
        assert line[0] == "info" and line[2] == "not identified: the model does not explain the log", line
    assert not (out / "scenario.toml").exists()
    assert (out / "figures" / "calibration_residuals.png").is_file()


def test_one_fitted_parameter_is_one_parameter(misfit):
    from twin.commands.calibrate import calibration_summary
    from twin.presentation.summary import format_summary

    doc = dict(misfit["doc"], parameters={"K_L": misfit["doc"]["parameters"]["K_L"]})
    text = format_summary(calibration_summary(doc, misfit["out"]))
    assert text.startswith("belt-twin calibrate: 1 parameter fitted to ")
