"""``belt-twin excite`` and ``belt-twin calibrate``: the synthetic truth recovered, intervals, bad logs, round trip.

The synthetic machine is the twin with its belt stiffness, belt damping,
backlash and both Coulomb friction levels moved by 15-25 % from the prior,
driven open-loop by a 3 s ``excite`` profile, its angles given 0.5 count of
Gaussian noise and read by the 16000-count encoders (``twin.calibration.synthetic``,
plain ``mj_step``, not the calibration's rollout). The physics step is 2.5e-4 s
in prior and truth alike (the twin's step is a scenario parameter) to keep the
fit short. The static levels and Stribeck velocities are moved and fitted on a
second log, the ramps of a slow profile (the ``breakaway`` fixture).
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from twin.calibration.excitation import excitation_profile
from twin.calibration.intervals import sandwich_covariance
from twin.calibration.synthetic import synthetic_log
from twin.cli import main
from twin.scenario import load_scenario, scenario_from_dict

# each module-scoped fixture is built once: the tests of one fixture run on one xdist worker (pyproject.toml);
# the ``breakaway`` and ``closed_loop_log`` tests are groups of their own, free to go to the other worker
pytestmark = pytest.mark.xdist_group("calibration")

PRIOR = """
name = "calib-test"
duration = 0.2
physics_timestep = 0.00025

[excitation]
duration = 3.0

[calibration]
parameters = ["K_L", "c_belt", "backlash", "lugre_drive.coulomb", "lugre_load.coulomb"]

[comparison]
front_points = 2
synthesis = "lmi"
baselines = false
"""
NOISE_COUNTS = 0.5
MOVES = {"K_L": 1.2, "c_belt": 0.75, "backlash": 1.25, "lugre_drive.coulomb": 1.2, "lugre_load.coulomb": 0.8}
TOLERANCE = {"K_L": 0.03, "backlash": 0.03, "c_belt": 0.10, "lugre_drive.coulomb": 0.10,
             "lugre_load.coulomb": 0.10}


def _moved(scenario, moves):
    plant = scenario.plant
    top, discs = {}, {}
    for name, factor in moves.items():
        if "." in name:
            disc, field = name.split(".")
            discs.setdefault(disc, {})[field] = getattr(getattr(plant, disc), field) * factor
        else:
            top[name] = getattr(plant, name) * factor
    for disc, fields in discs.items():
        top[disc] = dataclasses.replace(getattr(plant, disc), **fields)
    return dataclasses.replace(scenario, plant=dataclasses.replace(plant, **top))


def _value(scenario, name):
    obj = scenario.plant
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """excite -> synthetic machine -> calibrate, once for the module."""
    root = tmp_path_factory.mktemp("calibration")
    prior_file = root / "prior.toml"
    prior_file.write_text(PRIOR)
    assert main(["excite", "--scenario", str(prior_file), "--out", str(root / "excite")]) == 0
    prior = load_scenario(prior_file)
    truth = _moved(prior, MOVES)
    tau = np.loadtxt(root / "excite" / "excitation.csv", delimiter=",", skiprows=1)[:, 1]
    log = root / "machine.csv"
    synthetic_log(truth, tau, noise_counts=NOISE_COUNTS, seed=7, out=log)
    out = root / "calibrated"
    assert main(["calibrate", str(log), "--scenario", str(prior_file), "--out", str(out)]) == 0
    doc = json.loads((out / "calibration.json").read_text())
    return {"root": root, "prior": prior, "truth": truth, "log": log, "out": out, "doc": doc,
            "prior_file": prior_file}


def test_excite_writes_a_named_profile_within_the_limit(loop):
    folder = loop["root"] / "excite"
    data = np.loadtxt(folder / "excitation.csv", delimiter=",", skiprows=1)
    prior = loop["prior"]
    assert data.shape == (3000, 2)
    assert np.allclose(np.diff(data[:, 0]), prior.control_period, rtol=0, atol=1e-12)
    assert np.max(np.abs(data[:, 1])) <= prior.plant.torque_limit
    text = (folder / "PLAYING.md").read_text()
    for segment in ("rest", "ramps", "steps", "chirp"):
        assert f"| {segment} |" in text
    assert "t,tau,theta_d,theta_l" in text and (folder / "figures" / "excitation.png").is_file()
    # the chirp's instantaneous frequency sweeps the band, which holds every corner's belt mode
    profile = excitation_profile(prior.excitation, sample_time=prior.control_period, torque_limit=0.5)
    chirp = profile.segment_of("chirp")
    sel = (profile.t >= chirp.start) & (profile.t < chirp.end)
    crossings = np.flatnonzero(np.diff(np.signbit(profile.tau[sel])))
    # zero crossings of sin(phi) are pi apart in phase: mean frequency = pi * crossings / length
    mean_w = math.pi * (crossings.size - 1) / (profile.t[sel][crossings[-1]] - profile.t[sel][crossings[0]])
    assert mean_w == pytest.approx(sum(prior.excitation.band) / 2, rel=0.03)


def test_synthetic_truth_is_recovered_within_its_intervals(loop):
    doc, truth, prior = loop["doc"], loop["truth"], loop["prior"]
    assert set(doc["parameters"]) == set(MOVES)
    for name, p in doc["parameters"].items():
        true = _value(truth, name)
        assert p["prior"] == pytest.approx(_value(prior, name))
        assert p["estimate"] == pytest.approx(true, rel=TOLERANCE[name]), name
        lo, hi = p["interval_95"]
        assert lo <= true <= hi, (name, true, lo, hi)
        assert not p["bound_hit"]
    # the residual falls to the noise level: Gaussian noise then the encoder's floor
    floor = math.sqrt(NOISE_COUNTS**2 + 1.0 / 12.0)
    after, before = doc["residual_rms"]["after"]["counts"], doc["residual_rms"]["before"]["counts"]
    for angle in ("theta_d", "theta_l"):
        assert after[angle] == pytest.approx(floor, rel=0.15)
        assert before[angle] > 5 * floor
        # the model is right: the adequacy test says so, its floor the noise level
        judged = doc["adequacy"]["angles"][angle]
        assert judged["holds"] and judged["floor_counts"] == pytest.approx(floor, rel=0.08), judged
        assert judged["rms_ratio"] < 1.1 and judged["p_value"] > doc["adequacy"]["alpha"], judged
    assert doc["adequacy"]["model_explains_log"] is True and all(p["identified"] for p in doc["parameters"].values())
    q = prior.plant.encoder_resolution
    assert doc["residual_rms"]["after"]["rad"]["both"] == pytest.approx(after["both"] * q)
    assert doc["log"]["quantized"] is True
    corr = np.array(doc["correlation"]["matrix"], dtype=float)
    assert np.allclose(np.diag(corr), 1.0) and np.allclose(corr, corr.T)
    report = (loop["out"] / "report.md").read_text()
    assert "95 % interval" in report and "figures/calibration_angles.png" in report
    for figure in ("calibration_angles.png", "calibration_residuals.png"):
        assert (loop["out"] / "figures" / figure).read_bytes()[:4] == b"\x89PNG"


def test_calibrated_scenario_round_trips_through_reproduce(loop, isolated):
    """The calibrated scenario, fitted values and ``[calibration]`` record, is what ``reproduce`` resolves.

    The prior sets the fair comparison's fronts to two points and its family to the LMI one
    (``[comparison] front_points = 2``, ``synthesis = "lmi"``, ``baselines = false``, as tests/paper/test_reproduce.py
    does; the fronts' and the refined family's own tests are tests/paper/test_comparison.py and
    tests/controllers): the round trip is the same contract (every field of the scenario read back
    equal, more non-defaults among them), at a fraction of the refined family's cost.
    """
    scenario_file = loop["out"] / "scenario.toml"
    calibrated = load_scenario(scenario_file)
    assert calibrated.calibration.source_log == str(loop["log"].resolve())
    assert set(calibrated.calibration.fitted) == set(MOVES)
    for name, p in loop["doc"]["parameters"].items():
        assert _value(calibrated, name) == p["estimate"]
    out = loop["root"] / "reproduced"
    assert main(["reproduce", "--scenario", str(scenario_file), "--out", str(out)]) == 0
    resolved = load_scenario(out / "scenario.toml")
    assert resolved == calibrated


def test_sandwich_covariance_is_the_toolbox_covariance_for_independent_residuals():
    from mujoco import sysid

    rng = np.random.default_rng(3)
    J = rng.normal(size=(2000, 3))
    r = rng.normal(scale=0.7, size=2000)
    toolbox, _ = sysid.calculate_intervals([r], J)
    # the toolbox's s^2 (J^T J)^-1 against the sandwich without lags: equal in expectation;
    # for this draw within the sampling error of the score's second moment (a few %)
    ours = sandwich_covariance(J, r, lag=0)
    assert np.allclose(np.diag(ours), np.diag(toolbox), rtol=0.1)
    # a residual held for 20 samples (an encoder's count) has ~20 times the variance of the mean
    held = np.repeat(rng.normal(scale=0.7, size=100), 20)
    Jc = np.repeat(np.ones((100, 1)), 20, axis=0)
    naive = sysid.calculate_intervals([held], Jc)[0][0, 0]
    assert sandwich_covariance(Jc, held, lag=40)[0, 0] > 8 * naive


# The breakaway fixture: static levels and Stribeck velocities. The 3 s profile above hardly shows them
# (moving all four by 15-30 % changes its readings by 0.6 counts RMS against 0.58 of noise), so they get
# their own log: the ramps segment alone of a profile whose ramps are slow (one 3.7 s triangle to the
# default 0.08 N m, near the default 12 s profile's 4.8 s cycle), every other parameter at the truth.
FRICTION_MOVES = {"lugre_drive.static": 1.3, "lugre_drive.stribeck_velocity": 1.25,
                  "lugre_load.static": 0.85, "lugre_load.stribeck_velocity": 0.8}
# The load turns slowly only briefly after each breakaway: its Stribeck velocity is not identified by
# the ramps (95 % half-width ~18 % of the estimate); the report must say so and still hold the truth.
NOT_IDENTIFIED = {"lugre_load.stribeck_velocity"}


@pytest.fixture(scope="module")
def breakaway(tmp_path_factory):
    """The ramps of a slow profile played on docs/calibration.md's synthetic machine (``synthetic.MOVES``: every
    default parameter moved by 10-30 %), calibrated for the static levels and Stribeck velocities from a
    prior that has every other parameter at the machine's value."""
    from twin.calibration import synthetic
    from twin.scenario import save_scenario
    from twin.scenario.excitation_settings import ExcitationSettings

    root = tmp_path_factory.mktemp("breakaway")
    base = scenario_from_dict(tomllib.loads(PRIOR))
    settings = ExcitationSettings(duration=4.0, ramp_fraction=0.95, step_fraction=0.02)
    base = dataclasses.replace(base, excitation=settings)
    assert {name: synthetic.MOVES[name] for name in FRICTION_MOVES} == FRICTION_MOVES
    prior = _moved(base, {k: v for k, v in synthetic.MOVES.items() if k not in FRICTION_MOVES})
    truth = _moved(base, synthetic.MOVES)
    profile = excitation_profile(settings, sample_time=prior.control_period, torque_limit=prior.plant.torque_limit)
    tau = profile.tau[profile.t < profile.segment_of("ramps").end]
    log = root / "ramps.csv"
    synthetic_log(truth, tau, noise_counts=NOISE_COUNTS, seed=7, out=log)
    save_scenario(prior, root / "prior.toml")
    out = root / "calibrated"
    assert main(["calibrate", str(log), "--scenario", str(root / "prior.toml"), "--out", str(out),
                 "--parameters", ",".join(FRICTION_MOVES)]) == 0
    return {"prior": prior, "truth": truth, "doc": json.loads((out / "calibration.json").read_text()),
            "report": (out / "report.md").read_text(), "samples": tau.size}


@pytest.mark.xdist_group("breakaway")
def test_static_levels_and_stribeck_velocities_are_recovered_from_the_ramps(breakaway):
    doc, truth, prior = breakaway["doc"], breakaway["truth"], breakaway["prior"]
    assert set(doc["parameters"]) == set(FRICTION_MOVES) and doc["log"]["samples"] == breakaway["samples"]
    for name, p in doc["parameters"].items():
        true = _value(truth, name)
        assert p["prior"] == pytest.approx(_value(prior, name))
        lo, hi = p["interval_95"]
        assert lo <= true <= hi, (name, true, lo, hi)
        assert not p["bound_hit"], name
        if name in NOT_IDENTIFIED:
            assert not p["identified"] and p["relative_half_width"] > prior.calibration.interval_fraction, p
            assert f"`plant.{name}`" in breakaway["report"].split("**Not identified by this log**")[1]
        else:
            assert p["identified"], (name, p)
            assert p["estimate"] == pytest.approx(true, rel=0.10), name
    floor = math.sqrt(NOISE_COUNTS**2 + 1.0 / 12.0)
    after, before = doc["residual_rms"]["after"]["counts"], doc["residual_rms"]["before"]["counts"]
    for angle in ("theta_d", "theta_l"):
        assert after[angle] == pytest.approx(floor, rel=0.15)
    assert before["both"] > 2 * floor  # the moves show: 2.2 times the noise level


@pytest.fixture(scope="module")
def closed_loop_log(tmp_path_factory):
    """A 0.8 s closed-loop step of robust_lq on a machine with a 15 % stiffer belt and 20 % less load
    damping: the run folder's trajectory CSV, its angles as the encoders read them (0.5 count noise)."""
    from twin.engine.scalar import run_closed_loop
    from twin.design.designs import design_one
    from twin.plant.encoders import quantize
    from twin.scenario import save_scenario
    from twin.runs.trajectory import Trajectory

    root = tmp_path_factory.mktemp("closed_loop")
    prior = dataclasses.replace(scenario_from_dict(tomllib.loads(PRIOR)), duration=0.8)
    truth = _moved(prior, {"K_L": 1.15, "c_l": 0.8})
    run = run_closed_loop(scenario=truth, design=design_one(prior, "robust_lq"), plant_kind="twin",
                          case=truth.box.paper_case())
    q, rng = prior.plant.encoder_resolution, np.random.default_rng(1)
    cols = run.columns()
    for name in ("theta_d", "theta_l"):
        cols[name] = quantize(cols[name] + rng.normal(0.0, 0.5 * q, len(run)), q)
    log = root / "trajectories" / "robust_lq__twin__vertex1.csv"
    log.parent.mkdir()
    Trajectory.from_columns(cols).write_csv(log)
    save_scenario(prior, root / "prior.toml")
    return root, log, truth


@pytest.mark.xdist_group("closed_loop_log")
def test_closed_loop_log_calibrates_and_flags_what_it_does_not_identify(closed_loop_log, capsys):
    root, log, truth = closed_loop_log
    out = root / "calibrated"
    assert main(["calibrate", str(log), "--scenario", str(root / "prior.toml"), "--out", str(out),
                 "--parameters", "K_L,c_l,backlash"]) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / "calibration.json").read_text())
    assert doc["log"]["quantized"] is True and doc["log"]["samples"] == 801
    for name in ("K_L", "c_l"):
        p = doc["parameters"][name]
        assert p["identified"] and p["estimate"] == pytest.approx(_value(truth, name), rel=0.03)
        assert p["interval_95"][0] <= _value(truth, name) <= p["interval_95"][1]
    # a step never turns back through the backlash: where in it the run started and its width trade off
    backlash = doc["parameters"]["backlash"]
    assert not backlash["identified"]
    assert backlash["relative_half_width"] is None or backlash["relative_half_width"] > 0.1
    assert "**Not identified by this log**" in (out / "report.md").read_text()
    # not identified is information, not a failed check: FAILS is for the model's adequacy only
    assert any(line.split()[:4] == ["info", "plant.backlash", "not", "identified:"]
               for line in printed.splitlines()), printed
    assert any(line.split()[:2] == ["holds", "model"] for line in printed.splitlines()), printed
    assert doc["adequacy"]["model_explains_log"] is True
    assert "belt-twin validate --scenario" in printed


@pytest.mark.xdist_group("closed_loop_log")
def test_a_fit_that_does_not_converge_writes_nothing(closed_loop_log, capsys):
    root, log, _ = closed_loop_log
    prior = root / "prior_one_iteration.toml"
    prior.write_text((root / "prior.toml").read_text().replace("max_iterations = 40", "max_iterations = 1"))
    out = root / "not_converged"
    assert main(["calibrate", str(log), "--scenario", str(prior), "--out", str(out), "--parameters", "K_L"]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    failure = [line for line in lines if line.startswith("belt-twin calibrate:")]
    assert failure == [lines[-1]] and "did not converge" in failure[0] and "best residual RMS" in failure[0], lines
    assert not out.exists() and not list(root.glob(".not_converged*"))
    # the progress before it: what is fitted, then one line per iteration (residual, what moved, the time)
    assert lines[0].startswith("calibrate: fitting K_L to ") and lines[0].endswith(" samples (one line per "
                                                                                  "optimizer iteration)")
    [step] = [line for line in lines if ", iteration 1: residual RMS " in line]
    after, before = (float(v) for v in step.split("residual RMS ")[1].split(" counts (from ")[:1]
                     + step.split(" counts (from ")[1].split(")")[:1])
    assert 0 < after <= before, step  # the optimizer's step is accepted only when it lowers the residual
    assert "moved: K_L " in step and " s elapsed, at most 0 more iterations" in step, step


@pytest.mark.xdist_group("closed_loop_log")
def test_a_fit_that_has_not_converged_identifies_nothing_and_exits_1(closed_loop_log, capsys, monkeypatch):
    """The check's contract (its threshold is tested on a linear model in test_convergence.py): with a limit
    no predicted decrease can meet, the same fit is reported not converged everywhere it speaks."""
    from twin.calibration import convergence

    root, log, _ = closed_loop_log
    monkeypatch.setattr(convergence, "CONVERGENCE_LIMIT", -1.0)
    out = root / "unconverged"
    assert main(["calibrate", str(log), "--scenario", str(root / "prior.toml"), "--out", str(out),
                 "--parameters", "K_L,c_l"]) == 1
    lines = capsys.readouterr().out.splitlines()
    doc = json.loads((out / "calibration.json").read_text())
    block = doc["convergence"]
    assert block["converged"] is False and block["limit"] == -1.0 and block["chi2"] >= 0.0
    assert block["message"].startswith("the fit has not converged: a further Gauss-Newton step predicts")
    assert doc["adequacy"]["model_explains_log"] is True  # the residual alone would not have told
    assert not doc["parameters"]["K_L"]["identified"]
    assert lines[0].startswith("belt-twin calibrate: 2 parameters fitted") and "NOT CONVERGED" in lines[0]
    assert any(line.split()[:2] == ["FAILS", "fit"] and block["message"] in line for line in lines), lines
    assert any(line.split(None, 2)[:2] == ["info", "plant.K_L"]
               and line.split(None, 2)[2] == "not identified: the fit has not converged" for line in lines), lines
    assert not any(line.strip().startswith("Next:") for line in lines)
    report = (out / "report.md").read_text()
    assert "**Not converged: the fit stopped short of its optimum**" in report
    assert "**No parameter is identified**: the fit has not converged" in report
    assert not (out / "scenario.toml").exists() and (out / "figures" / "calibration_angles.png").is_file()
