"""The effort-matched comparison: designs at the budget, monotone fronts, certified designs, the files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from controllers.spec import DesignSpec
from twin.cli import main
from twin.errors import ParameterError
from twin.paper.comparison.folder import compare
from twin.paper.comparison.matching import match_design
from twin.runs.metrics import METRIC_KEYS
from twin.runs.trajectory import read_trajectory
from twin.scenario import Scenario
from twin.scenario.comparison_settings import ComparisonSettings

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("comparison")

# a shorter run and a two-point front keep the study small; the matching, the certificates
# (11 x 11 grid) and the files are the real ones
SMALL = dataclasses.replace(Scenario(name="small"), duration=1.5,
                            comparison=ComparisonSettings(front_points=2, front_span=(0.5, 3.0)))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "run"
    result = compare(SMALL, out, workers=1)
    return result.path


@pytest.fixture(scope="module")
def doc(folder):
    return json.loads((folder / "comparison.json").read_text())


def test_matched_designs_peak_at_the_budget_on_the_twin(doc, folder):
    budget = 0.9 * SMALL.plant.torque_limit
    assert doc["budget_nm"] == pytest.approx(budget, rel=1e-12)
    for name, d in doc["designs"].items():
        assert d["twin_peak_torque_nm"] == pytest.approx(budget, rel=0.03), name
        twin_runs = [e for e in d["tuning"] if e["plant"] == "twin"]
        assert twin_runs[-1]["W_e"] == d["W_e"] or any(e["W_e"] == d["W_e"] for e in twin_runs)
        assert d["spec"]["W_e"] == d["W_e"]
        # every other weight is common to the three designs
        assert d["spec"]["W_x"][:4] == list(SMALL.comparison.W_x) and d["spec"]["W_u"] == SMALL.comparison.W_u


def test_raising_the_budget_never_raises_the_iae(doc):
    for name, front in doc["fronts"].items():
        points = [p for p in front if p["metrics"]["paper_case"] is not None]
        assert len(points) == len(front) == 3  # 2 points and the matched one: none dropped
        effort = [p["metrics"]["paper_case"]["peak_torque_nm"] for p in points]
        iae = [p["metrics"]["paper_case"]["iae"] for p in points]
        order = np.argsort(effort, kind="stable")
        for a, b in zip(order, order[1:]):
            if effort[b] > effort[a]:
                assert iae[b] <= iae[a] * (1 + 1e-9), (name, effort[a], effort[b])
        assert sum(p["matched"] for p in front) == 1


def test_certified_matched_designs_hold_on_the_dense_grid(folder):
    data = json.loads((folder / "controllers.json").read_text())
    for name in ("hinf", "hinf_backlash", "robust_lq"):
        loop = data[name]["loop_certificate"]
        assert loop["ok"] and not loop["relies_on_friction"], name
        assert loop["points"] == 121
        checks = {(c["operating_point"], c["friction"], c["delay"]) for c in loop["checks"]}
        assert checks == {(op, f, d) for op in ("rest", "manoeuvre") for f in (True, False) for d in (0, 1)}
        assert all(c["spectral_radius"] <= loop["radius_bound"] for c in loop["checks"])
        assert data[name]["certificate"]["ok"] and data[name]["lyapunov_condition"] > 1
    doc = json.loads((folder / "comparison.json").read_text())
    assert all(p["certified"] for p in doc["fronts"]["hinf"])  # no hinf of the family cancels friction


def test_the_matched_hinf_feeds_back_no_bristle_estimate(folder):
    hinf = json.loads((folder / "controllers.json").read_text())["hinf"]
    K = dict(zip(hinf["state_names"], hinf["K"][0]))
    assert K["z_d"] == 0.0 and K["z_l"] == 0.0  # exactly: the structured law, not a small gain
    assert all(K[n] != 0.0 for n in ("theta_d", "theta_l", "omega_d", "omega_l", "int_e"))
    assert hinf["spec"]["bristle_feedback"] is False and hinf["spec"]["friction_free_vertices"] is True
    # designed on the polytope from no friction to the linearized one: both certified
    names = [v["name"] for v in hinf["certificate"]["vertices"]]
    assert names == [*(f"vertex{i}" for i in range(1, 5)), *(f"vertex{i}_friction_free" for i in range(1, 5))]
    free = hinf["vertices"][4]
    A = np.array(free["A"])
    assert np.all(A[2:4, 4:6] == 0.0) and A[4, 2] == A[5, 3] == 1.0  # no friction on the discs, bristles kept
    # without friction the structured law's loop is the mechanical loop alone: the same radius
    # with and without the (unused) bristle observer, at rest and sliding
    without = {c["operating_point"]: c["spectral_radius"] for c in hinf["loop_certificate"]["checks"]
               if not c["friction"] and c["delay"] == 0}
    assert without["rest"] == pytest.approx(without["manoeuvre"], rel=1e-12)


def test_comparison_json_contract(doc, folder):
    assert set(doc) >= {"budget_nm", "budget_fraction", "torque_limit_nm", "paper_case", "family", "designs",
                        "fronts", "verdicts"}
    assert doc["paper_case"] == SMALL.box.paper_case().name
    vertices = {c.name for c in SMALL.box.vertices()}
    for name, d in doc["designs"].items():
        assert set(d) >= {"W_e", "twin_peak_torque_nm", "worst_vertex", "metrics", "backlash", "certificate"}
        assert d["worst_vertex"] in vertices
        for where in ("paper_case", "worst_vertex"):
            assert list(d["metrics"][where]) == list(METRIC_KEYS)
        b = d["backlash"]
        assert b["iae_increase"] == pytest.approx(b["iae_with_gap"] - b["iae_gap_closed"], rel=1e-12)
        # the RMS deviation, recomputed from the stored trajectory and a gap-closed rerun would repeat
        # the study; its bound is: no more than the largest deviation
        assert 0 <= b["rms_deviation_rad"] <= b["max_deviation_rad"]
        for p in doc["fronts"][name]:
            assert p["status"] in ("certified", "uncertified", "infeasible", "diverged")
            assert p["certified"] == (p["status"] == "certified")
            assert (p["reason"] is None) == p["certified"]
    for v in doc["verdicts"]:
        assert set(v) >= {"claim", "controller", "plant", "case", "definition", "holds", "measured", "evidence"}
    assert (folder / "figures" / "front_iae_torque.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "## Fair comparison" in (folder / "report.md").read_text()
    for name in doc["designs"]:
        for case in SMALL.box.cases():
            traj = read_trajectory(folder / "trajectories" / f"{name}__twin__{case.name}.csv")
            if case.name == doc["paper_case"]:
                peak = float(np.abs(traj.tau).max())  # the stored run (encoder counts on)
                assert peak <= SMALL.plant.torque_limit * (1 + 1e-12)


def test_an_unreachable_budget_names_the_design_and_the_best_torque():
    sc = dataclasses.replace(SMALL, comparison=ComparisonSettings(W_e_start=0.1, W_e_bounds=(0.05, 0.2)))
    with pytest.raises(ParameterError) as err:
        match_design(sc, "robust_lq")
    assert err.value.name == "comparison.robust_lq"
    assert "best reachable" in str(err.value) and "N m" in str(err.value)


def test_the_matched_designs_run_from_their_controllers_json(folder, tmp_path, isolated):
    scenario_file = folder / "scenario.toml"
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", str(scenario_file), "--controller", "robust_lq", "--plant", "twin",
                 "--case", SMALL.box.paper_case().name, "--design", str(folder / "controllers.json"),
                 "--out", str(out)]) == 0
    again = read_trajectory(next((out / "trajectories").iterdir()))
    stored = read_trajectory(folder / "trajectories" / f"robust_lq__twin__{SMALL.box.paper_case().name}.csv")
    np.testing.assert_array_equal(again.as_array(), stored.as_array())
    assert DesignSpec() == SMALL.design  # the stored designs, not the scenario's hand weights, ran


def test_a_map_that_is_not_monotone_stops_the_search_naming_the_points():
    from twin.paper.comparison.matching import MONOTONE_SLACK, Evaluation, _check_monotone

    rising = [Evaluation(4.0, "reduced", 0.30), Evaluation(8.0, "reduced", 0.40)]
    _check_monotone("hinf", rising)  # increasing: fine
    wobble = rising + [Evaluation(9.0, "reduced", 0.40 * (1 - MONOTONE_SLACK / 2))]
    _check_monotone("hinf", wobble)  # within the stated slack: fine
    falling = rising + [Evaluation(9.0, "reduced", 0.40 * (1 - 2 * MONOTONE_SLACK))]
    with pytest.raises(ParameterError) as err:
        _check_monotone("hinf", falling)
    assert err.value.name == "comparison.hinf" and "8 ->" in str(err.value) and "9 ->" in str(err.value)
    assert "not monotone" in str(err.value)
