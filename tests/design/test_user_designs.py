"""Bring your own controller: a python-control StateSpace runs on both plants, round-trips through
controllers.json bit for bit, and a bad one is refused with exit 2 and one line."""

from __future__ import annotations

import dataclasses
import json

import control
import numpy as np
import pytest

from controllers.export import law_statespace
from controllers.loop_certificate import deflated_spectral_radius, invariant_support
from controllers.runtime import VelocitySource
from twin.cli import main
from twin.errors import ParameterError
from twin.engine.scalar import run_closed_loop
from twin.design.designs import controllers_json, design_one
from twin.runs.metrics import trajectory_metrics
from twin.design.stored_designs import load_designs
from twin.design.user_designs import loop_statespace, user_design
from twin.scenario import Scenario, save_scenario

SHORT = dataclasses.replace(Scenario(name="short"), duration=1.0)
CASE = SHORT.box.paper_case()


def _pid_law():
    """The PID baseline's runtime law exported as python-control StateSpace: a controller made elsewhere."""
    pid = design_one(SHORT, "pid", loop=False)
    return law_statespace(pid.runtime_controller(torque_limit=None, velocity=VelocitySource.ESTIMATED))


def test_a_statespace_controller_runs_on_both_plants_and_round_trips_bit_for_bit(tmp_path):
    mine = user_design(SHORT, "mine", _pid_law())
    assert mine.loop_certificate.ok and not mine.to_dict()["certified"]  # no design model: never "certified"
    path = tmp_path / "controllers.json"
    path.write_bytes(controllers_json({"mine": mine}))
    back = load_designs(path, SHORT, names=["mine"])["mine"]
    for m in ("A", "B", "C", "D"):
        assert getattr(back.law, m).tobytes() == getattr(mine.law, m).tobytes()
    assert back.law.inputs == mine.law.inputs and back.loop_certificate.to_dict() == mine.loop_certificate.to_dict()
    for plant_kind in ("twin", "reduced"):
        a = run_closed_loop(scenario=SHORT, design=mine, plant_kind=plant_kind, case=CASE)
        b = run_closed_loop(scenario=SHORT, design=back, plant_kind=plant_kind, case=CASE)
        np.testing.assert_array_equal(a.as_array(), b.as_array())
        m = trajectory_metrics(a)
        assert abs(a.theta_l[-1] - SHORT.reference) < 0.01 * SHORT.reference and m.peak_torque_nm <= 0.5, plant_kind
    assert back.to_statespace().A.tobytes() == mine.law.A.tobytes()


def test_the_loops_export_as_statespace_and_track_the_reference():
    pid, mine = design_one(SHORT, "pid", loop=False), user_design(SHORT, "mine", _pid_law())
    for design in (pid, mine):
        loop = loop_statespace(SHORT, design, CASE, friction=False)
        assert loop.input_labels == ["reference"] and loop.output_labels == ["theta_l", "torque"]
        assert np.abs(np.linalg.eigvals(loop.A)).max() < 1
        assert control.dcgain(loop) == pytest.approx(np.array([[1.0], [0.0]]), abs=1e-9)  # integral action
    # with the bristles' pre-sliding spring at rest: z - theta is conserved per disc (two eigenvalues at 1),
    # the rest of the loop decays, as the loop certificate finds on its grid
    M = loop_statespace(SHORT, mine, CASE, friction=True).A
    rho, invariants = deflated_spectral_radius(M, invariant_support(6, "none"))
    assert invariants == 2 and rho < 1 and np.abs(np.linalg.eigvals(M)).max() == pytest.approx(1.0, abs=1e-9)


def _simulate(tmp_path, entry: dict) -> int:
    (tmp_path / "c.json").write_text(json.dumps({"mine": entry}))
    save_scenario(SHORT, tmp_path / "s.toml")
    return main(["simulate", "--scenario", str(tmp_path / "s.toml"), "--controller", "mine", "--plant", "reduced",
                 "--case", CASE.name, "--design", str(tmp_path / "c.json"), "--out", str(tmp_path / "out")])


def test_the_cli_runs_a_law_from_controllers_json(tmp_path, isolated, capsys):
    law = user_design(SHORT, "mine", _pid_law()).law
    assert _simulate(tmp_path, law.to_dict()) == 0
    assert (tmp_path / "out" / "trajectories" / f"mine__reduced__{CASE.name}.csv").is_file()
    assert "mine: W_e = none (a user's law), NOT CERTIFIED" in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    (dict(B=[[1.0, 0.0]]), "mine.B = [1, 2]: expected shape (8, 3): one column per input"),
    (dict(inputs=["theta_l", "omega_l", "reference"]), "mine.inputs = ['theta_l', 'omega_l', 'reference']"),
    (dict(sample_time=0.002), "mine.sample_time = 0.002: expected the scenario's control_period = 0.001 s"),
])
def test_a_law_of_the_wrong_size_or_period_is_exit_2_and_one_line(change, message, tmp_path, isolated, capsys):
    entry = {**user_design(SHORT, "mine", _pid_law()).law.to_dict(), **change}
    assert _simulate(tmp_path, entry) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and not (tmp_path / "out").exists()


def test_an_unstable_loop_is_refused_naming_the_loop_certificate(tmp_path, isolated, capsys):
    # an unstable controller mode (1.01 per sample) that the loop keeps: radius 1.013 with the friction
    unstable = control.ss([[1.01]], [[1.0]], [[1.0]], [[0.0]], SHORT.control_period, inputs=["theta_l"])
    with pytest.raises(ParameterError, match=r"mine.loop_certificate = 'sampled spectral radius 1.01\d+ at "):
        user_design(SHORT, "mine", unstable)
    # a positive feedback u = 5 theta_l is held at rest by the bristles' pre-sliding spring (radius 0.994) and
    # diverges without friction (1.029): refused only as not certified, like a stored design that relies on it
    relies = user_design(SHORT, "mine", control.ss([[0.5]], [[0.0]], [[0.0]], [[5.0]], SHORT.control_period,
                                                   inputs=["theta_l"]))
    assert relies.loop_certificate.relies_on_friction and not relies.loop_certificate.ok
    entry = user_design(SHORT, "mine", unstable, allow_uncertified=True).law.to_dict()
    assert _simulate(tmp_path, entry) == 2
    assert "mine.loop_certificate" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_validate_refuses_a_law_it_cannot_batch_before_writing(tmp_path, isolated, capsys):
    (tmp_path / "c.json").write_text(json.dumps({n: user_design(SHORT, n, _pid_law()).to_dict()
                                                 for n in ("hinf", "hinf_backlash", "robust_lq")}))
    save_scenario(SHORT, tmp_path / "s.toml")
    assert main(["validate", "--scenario", str(tmp_path / "s.toml"), "--design", str(tmp_path / "c.json"),
                 "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "hinf = \"a user's state-space law\": expected designs with a gain K" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
