"""The effort-matched comparison: designs at the budget, monotone fronts, certified designs, the files."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from controllers.registry import paper_names
from controllers.spec import DesignSpec, LoopCertificateSpec
from twin.cli import main
from twin.errors import ParameterError
from twin.paper.comparison.matching import match_design
from twin.paper.comparison.study import comparison_steps
from twin.paper.report import MARGIN_HEADER
from twin.runs.metrics import METRIC_KEYS
from twin.runs.trajectory import read_trajectory
from twin.scenario import Scenario
from twin.scenario.comparison_settings import ComparisonSettings
from support.paper_run import PAPER, PROGRESS

# its fixture is the reproduce of tests/paper/conftest.py, built once for this file and test_reproduce.py:
# both run whole on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("paper")

#: A shorter run for the tests that run a comparison of their own (the matching's refusals).
SMALL = dataclasses.replace(Scenario(name="small"), duration=1.5,
                            comparison=ComparisonSettings(front_points=2, front_span=(0.5, 3.0)))


@pytest.fixture(scope="module")
def folder(paper_run):
    """The fair comparison's files of the paper's reproduce (:data:`support.paper_run.PAPER`)."""
    return paper_run[0]


def test_the_progress_counts_every_step_it_says_with_each_ones_own_time(paper_run):
    # reproduce's announcement, then the comparison's steps (the rest: test_reproduce.py)
    lines = PROGRESS.getvalue().splitlines()[1:1 + comparison_steps(PAPER)]
    counted = [re.match(r"\[\s*(\d+)/(\d+)\] (.*) \((\d+\.\d\d) s\)$", line) for line in lines]
    assert all(counted) and len(counted) == comparison_steps(PAPER), lines  # every line an item, timed
    # each item's own time, measured where it ran: a run of 5 s of twin takes more than 5 ms, also when its
    # result is collected long after it finished (before, such lines said "(0.00 s)")
    assert min(float(m.group(4)) for m in counted) >= 0.01, lines


def _ran(folder) -> set[str]:
    """The designs reproduce ran, with their ``trajectories/`` (the PID baseline is compared, not run there)."""
    return set(json.loads((folder / "controllers.json").read_text()))


@pytest.fixture(scope="module")
def doc(folder):
    return json.loads((folder / "comparison.json").read_text())


def test_matched_designs_peak_at_the_budget_on_the_twin(doc, folder):
    budget = 0.9 * PAPER.plant.torque_limit
    assert doc["budget_nm"] == pytest.approx(budget, rel=1e-12)
    for name, d in doc["designs"].items():
        assert d["twin_peak_torque_nm"] == pytest.approx(budget, rel=0.03), name
        twin_runs = [e for e in d["tuning"] if e["plant_kind"] == "twin"]
        assert twin_runs[-1]["W_e"] == d["W_e"] or any(e["W_e"] == d["W_e"] for e in twin_runs)
        assert d["spec"]["W_e"] == d["W_e"]
        # every other weight is common to the three designs
        assert d["spec"]["W_x"][:4] == list(PAPER.comparison.W_x) and d["spec"]["W_u"] == PAPER.comparison.W_u


def test_raising_the_budget_never_raises_the_iae(doc):
    for name, front in doc["fronts"].items():
        if not doc["designs"][name]["paper"]:
            continue  # a baseline's front (the PID's overshoots past its matched gain): test_the_pid_baseline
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
        assert checks == {("rest", f, d) for f in (True, False) for d in (0, 1)}
        assert all(c["spectral_radius"] <= loop["radius_bound"] for c in loop["checks"])
        # the matched designs are final: their margins are computed, with and without the friction
        assert [m["friction"] for m in loop["margins"]] == [True, False]
        for m in loop["margins"]:
            assert m["points"] == 121 and not m["unstable_points"] and m["delay_test_agrees"]
            assert m["tolerated_delay_samples"] == math.ceil(m["delay_margin_samples"]) - 1 >= 1
            assert m["gain_margin"] > 1 and 0 < m["disk_margin"] < 2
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


def test_comparison_json_contract(doc, folder):
    assert set(doc) >= {"budget_nm", "budget_fraction", "torque_limit_nm", "paper_case", "family", "designs",
                        "fronts", "verdicts"}
    assert doc["paper_case"] == PAPER.box.paper_case().name
    vertices = {c.name for c in PAPER.box.vertices()}
    for name, d in doc["designs"].items():
        assert set(d) >= {"W_e", "twin_peak_torque_nm", "worst_vertex", "metrics", "backlash_sensitivity", "certificate"}
        assert d["worst_vertex"] in vertices
        for where in ("paper_case", "worst_vertex"):
            assert list(d["metrics"][where]) == list(METRIC_KEYS)
        b = d["backlash_sensitivity"]
        assert b["iae_increase"] == pytest.approx(b["iae_with_backlash"] - b["iae_backlash_closed"], rel=1e-12)
        # the RMS deviation, recomputed from the stored trajectory and a gap-closed rerun would repeat
        # the study; its bound is: no more than the largest deviation
        assert 0 <= b["rms_deviation_rad"] <= b["max_deviation_rad"]
        for p in doc["fronts"][name]:
            assert p["status"] in ("certified", "uncertified", "infeasible", "diverged")
            assert p["certified"] == (p["status"] == "certified")
            assert (p["reason"] is None) == p["certified"]
    for v in doc["verdicts"]:
        assert set(v) >= {"claim", "controller", "plant_kind", "case", "definition", "holds", "measured", "evidence"}
    assert (folder / "figures" / "front_iae_torque.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (folder / "report.md").read_text()
    assert "## Fair comparison" in report
    for name, d in doc["designs"].items():  # the smallest margins beside IAE, as comparison.json has them
        ms = d["certificate"]["margins"]
        disk = min(ms, key=lambda m: m["disk_margin"])
        delay = min(ms, key=lambda m: m["delay_margin_samples"])
        fair = report.split("## Fair comparison", 1)[1].splitlines()  # its table, not the Designs table above
        header = next(line for line in fair if line.startswith("| design |"))
        first = [c.strip() for c in header.split("|")[1:-1]].index(MARGIN_HEADER[0])
        row = next(line for line in fair if line.startswith(f"| {name} |"))
        cells = [c.strip() for c in row.split("|")[1:-1]]
        assert cells[first:first + 3] == [f"{disk['disk_gain_margin_db']:.3g} / {disk['disk_phase_margin_deg']:.3g}",
                              f"{min(m['gain_margin'] for m in ms):.3g}",
                              f"{delay['delay_margin_samples']:.3g} ({delay['tolerated_delay_samples']} tolerated)"]
    for name in _ran(folder):
        for case in PAPER.box.cases():
            traj = read_trajectory(folder / "trajectories" / f"{name}__twin__{case.name}.csv")
            if case.name == doc["paper_case"]:
                peak = float(np.abs(traj.tau).max())  # the stored run (encoder counts on)
                assert peak <= PAPER.plant.torque_limit * (1 + 1e-12)


def test_the_refined_designs_are_compared_tight_and_beside_the_lmi_family(doc, folder):
    """The default family is the refined one: certified within 1.10 of its true worst case, never worse than its
    LMI start, each on its own objective best or flagged; the LMI family matched to the same budget beside it."""
    assert doc["synthesis"] == "refined" == PAPER.comparison.synthesis
    for name in ("hinf", "hinf_backlash"):
        d = doc["designs"][name]
        r, s = d["synthesis"], d["sampled_loop"]
        assert r["refined"] and r["refinement_accepted"] and d["certificate"]["status"] == "certified"
        assert 1.0 <= r["tightness"] <= 1.10, r
        assert r["true_worst_case"] <= r["lmi_true_worst_case"]
        assert s["continuous"] == r["true_worst_case"]
        assert math.isfinite(s["sampled_no_delay"]) and math.isfinite(s["sampled_one_sample_delay"])
    assert doc["designs"]["robust_lq"]["sampled_loop"] is None  # a cost, not a norm
    report = (folder / "report.md").read_text()
    cross = doc["cross_objectives"]
    for o in cross["values"]:
        assert cross["own_is_best"][o] == (cross["own_gap"][o] == 0.0)
        if not cross["own_is_best"][o]:
            assert f"no: +{100 * cross['own_gap'][o]:.1f} %" in report
    lmi = doc["lmi_family"]
    assert set(lmi["designs"]) == set(paper_names()) < set(doc["designs"])
    for name, e in lmi["designs"].items():
        assert not e["synthesis"]["refined"]
        assert abs(e["twin_peak_torque_nm"] / doc["budget_nm"] - 1) <= PAPER.comparison.acceptance
        assert e["tuning"][-1]["plant_kind"] == "twin"
    assert "Both synthesis families at equal effort" in report and "LMI (common X)" in report
    assert isinstance(lmi["claim_1"]["holds"], bool)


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
                 "--case", PAPER.box.paper_case().name, "--design", str(folder / "controllers.json"),
                 "--out", str(out)]) == 0
    again = read_trajectory(next((out / "trajectories").iterdir()))
    stored = read_trajectory(folder / "trajectories" / f"robust_lq__twin__{PAPER.box.paper_case().name}.csv")
    np.testing.assert_array_equal(again.as_array(), stored.as_array())
    assert DesignSpec() == PAPER.design  # the stored designs, not the scenario's hand weights, ran


def test_simulate_runs_the_matched_design_bit_for_bit(folder, tmp_path, isolated, capsys):
    """Without --design, simulate resolves the same matched design the comparison ran (docs/designs.md)."""
    out = tmp_path / "sim"
    assert main(["simulate", "--scenario", str(folder / "scenario.toml"), "--controller", "hinf", "--plant", "twin",
                 "--case", "vertex2", "--out", str(out)]) == 0
    again = read_trajectory(out / "trajectories" / "hinf__twin__vertex2.csv")
    matched = read_trajectory(folder / "trajectories" / "hinf__twin__vertex2.csv")
    np.testing.assert_array_equal(again.as_array(), matched.as_array())
    W_e = json.loads((folder / "comparison.json").read_text())["designs"]["hinf"]["W_e"]
    named = json.loads((out / "metrics.json").read_text())["design_set"]
    assert named["source"] == "matched" and named["designs"]["hinf"]["W_e"] == W_e != PAPER.design.hinf.W_e
    compared = json.loads((folder / "metrics.json").read_text())["design_set"]
    assert named["designs"]["hinf"] == compared["designs"]["hinf"]  # the same record as compare's
    # a final design: its loop's margins computed, the very ones the comparison's matched design carries
    margins = json.loads((out / "controllers.json").read_text())["hinf"]["loop_certificate"]["margins"]
    assert margins and margins == json.loads((folder / "controllers.json").read_text())["hinf"]["loop_certificate"][
        "margins"]
    printed = capsys.readouterr().out
    assert f"hinf: W_e = {W_e:.4g}, certified" in printed
    # the summary: what ran, the design set, the certificate, the metrics with their units, what next
    lines = printed.splitlines()
    assert lines[0] == "belt-twin simulate: hinf on the twin at vertex2"
    assert lines[lines.index("Designs") + 1].startswith("  design set: matched, ")
    assert "  holds  hinf  certified: every check of the design holds" in lines
    metrics = json.loads((out / "metrics.json").read_text())["hinf"]["twin"]["vertex2"]
    start = lines.index("Step metrics") + 3  # the title, the header and its rule
    rows = {line[2:28].strip(): line[28:].split() for line in lines[start:start + len(METRIC_KEYS)]}
    assert rows["peak torque"] == [f"{metrics['peak_torque_nm']:.4g}", "N", "m"]
    assert rows["integral of |error|"] == [f"{metrics['iae']:.4g}", "rad", "s"]
    assert rows["overshoot"][-1] == "%" and rows["settling time (2 % band)"][-1] == "s"
    assert [line for line in lines if line.startswith("Next: ")] == [
        f"Next: belt-twin review {out}", f"Next: belt-twin render {out}",
        "Next: belt-twin compare (every controller at equal effort)"]


def _left_rectangles(traj) -> float:
    """``integral tau^2 dt`` of the zero-order-held torque, recomputed here from the CSV's columns."""
    t, tau = np.asarray(traj.t), np.asarray(traj.tau)
    return float(sum(tau[k] ** 2 * (t[k + 1] - t[k]) for k in range(len(t) - 1)))


def test_the_effort_runs_are_in_the_folder_and_peak_at_the_budget(doc, folder):
    budget = doc["budget_nm"]
    for name, d in doc["designs"].items():
        for which in ("paper_case", "worst_vertex"):
            case = d["effort"][which]["case"]
            exact = read_trajectory(folder / "effort" / f"{name}__twin__{case}.csv")
            runs = [(exact, "exact_angles")]
            if name in _ran(folder):
                runs.append((read_trajectory(folder / "trajectories" / f"{name}__twin__{case}.csv"), "encoder_counts"))
            for traj, angles in runs:
                e = d["effort"][which][angles]
                assert float(np.abs(traj.tau).max()) == pytest.approx(e["peak_torque_nm"], rel=1e-12)
                n_at_limit = int(np.sum(np.abs(traj.tau) >= PAPER.plant.torque_limit * (1 - 1e-9)))
                assert e["saturated_samples"] == n_at_limit and e["saturated"] == (n_at_limit > 0)
        # the effort run at the paper's case is the run the budget was matched on
        exact = read_trajectory(folder / "effort" / f"{name}__twin__{doc['paper_case']}.csv")
        peak = float(np.abs(exact.tau).max())
        assert peak == pytest.approx(budget, rel=0.03), name
        assert peak == pytest.approx(d["twin_peak_torque_nm"], rel=1e-12), name
        # the judged metrics are the effort run's
        assert d["metrics"]["paper_case"]["peak_torque_nm"] == pytest.approx(peak, rel=1e-12)
        assert d["metrics"]["paper_case"]["iae"] != d["metrics_encoder_counts"]["paper_case"]["iae"]


def test_the_stored_effort_run_is_the_stored_design_with_exact_angles(folder):
    from twin.paper.comparison.front import case_run_task
    from twin.design.stored_designs import load_designs

    design = load_designs(folder / "controllers.json", PAPER)["hinf_backlash"]
    again, _ = case_run_task(PAPER, design, PAPER.box.paper_case(), exact_angles=True)
    stored = read_trajectory(folder / "effort" / f"hinf_backlash__twin__{PAPER.box.paper_case().name}.csv")
    np.testing.assert_array_equal(again.as_array(), stored.as_array())


def test_the_torque_energy_is_the_zero_order_hold_integral_of_the_csv(doc, folder):
    from twin.paper.comparison.effort import torque_energy

    for name, d in doc["designs"].items():
        case = doc["paper_case"]
        for sub, angles in (("effort", "exact_angles"), ("trajectories", "encoder_counts")):
            if sub == "trajectories" and name not in _ran(folder):
                continue
            traj = read_trajectory(folder / sub / f"{name}__twin__{case}.csv")
            energy = d["effort"]["paper_case"][angles]["torque_energy_n2m2s"]
            assert energy == pytest.approx(_left_rectangles(traj), rel=1e-12), (name, angles)
            # the trapezoid rule would count half of the last sample (never applied) and half of the first:
            # off by (tau_n^2 - tau_0^2) dt / 2, well outside the tolerance above (the run ends holding a torque)
            tau, dt = np.asarray(traj.tau), float(traj.t[1] - traj.t[0])
            trapezoid = float(np.trapezoid(tau ** 2, np.asarray(traj.t)))
            assert trapezoid - energy == pytest.approx((tau[-1] ** 2 - tau[0] ** 2) * dt / 2, rel=1e-6, abs=1e-15)
    # an oracle by hand: 0.3 N m held for 2 ms, then 0 -> 0.3^2 * 2e-3; the last sample is never applied
    t, tau = [0.0, 1e-3, 2e-3, 3e-3], [0.3, 0.3, 0.0, 0.4]
    assert torque_energy(t, tau) == pytest.approx(0.09 * 2e-3, rel=1e-15)
    assert float(np.trapezoid(np.square(tau), t)) == pytest.approx(0.09 * 1.5e-3 + 0.08e-3, rel=1e-12)  # not it


def test_a_run_at_the_limit_is_saturated_and_one_just_under_it_is_not():
    from twin.paper.comparison.effort import SATURATION_RTOL, run_effort
    from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory

    limit = 0.5

    def run(peak):
        cols = {c: np.zeros(3) for c in TRAJECTORY_COLUMNS}
        cols["t"], cols["tau"] = np.array([0.0, 1e-3, 2e-3]), np.array([0.1, -peak, 0.2])
        return run_effort(Trajectory(**cols), limit)

    assert run(limit).saturated and run(limit).saturated_samples == 1  # clipped: the limit itself
    assert run(limit * (1 - SATURATION_RTOL / 2)).saturated  # the clip's rounding
    assert not run(limit * (1 - 2 * SATURATION_RTOL)).saturated  # just under the limit
    assert not run(limit * (1 - 1e-3)).saturated and run(limit * (1 - 1e-3)).peak_torque_nm == limit * (1 - 1e-3)


def test_saturated_front_points_are_marked_and_the_worst_vertex_is_labelled(doc, folder):
    limit, budget = doc["torque_limit_nm"], doc["budget_nm"]
    assert doc["saturation"]["rtol"] == 1e-9
    marked = 0
    for name, front in doc["fronts"].items():
        for p in front:
            for where in ("paper_case", "worst_vertex"):
                e = p["effort"][where]
                assert p["saturated"][where] == e["saturated"] == (e["peak_torque_nm"] >= limit * (1 - 1e-9))
                assert e["peak_torque_nm"] == p["metrics"][where]["peak_torque_nm"]
                marked += p["saturated"][where]
        first = doc["designs"][name]["saturates_from_W_e"]
        for where in ("paper_case", "worst_vertex"):
            sat = [p["W_e"] for p in front if p["saturated"][where]]
            assert first[where] == (min(sat) if sat else None)
    assert marked > 0  # the fronts reach the limit (W_e up to 3x the matched one)
    # the label, recomputed from the worst vertex's effort runs
    equal = all(not d["effort"]["worst_vertex"]["exact_angles"]["saturated"]
                and abs(d["effort"]["worst_vertex"]["exact_angles"]["peak_torque_nm"] / budget - 1)
                <= PAPER.comparison.acceptance for d in doc["designs"].values())
    assert doc["worst_vertex_comparison"] == ("at equal effort" if equal else "not at equal effort")
    report = (folder / "report.md").read_text()
    assert f"The worst-vertex comparison is **{doc['worst_vertex_comparison']}**" in report
    header = next(ln for ln in report.splitlines() if ln.startswith("| design | W_e |  | status |"))
    columns = [c.strip() for c in header.strip("|").split("|")]
    at_limit, worst_at_limit = columns.index("at the limit"), columns.index("worst: at the limit")
    for name, front in doc["fronts"].items():
        rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in report.splitlines()
                if ln.startswith(f"| {name} |")]
        rows = [r for r in rows if len(r) == len(columns)]  # the front table's rows
        assert [r[at_limit] == "saturated" for r in rows] == [p["saturated"]["paper_case"] for p in front]
        assert [r[worst_at_limit] == "saturated" for r in rows] == [p["saturated"]["worst_vertex"] for p in front]
    assert all(v["definition"].endswith("Judged on the effort runs (exact angles), at equal effort.")
               for v in doc["verdicts"])


def test_the_folder_check_asks_for_the_effort_runs(folder, tmp_path):
    import shutil

    from twin.runs.folder import check_run_folder

    files = ("scenario.toml", "controllers.json", "metrics.json", "report.md")
    assert check_run_folder(folder, required_files=files).ok
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    (copy / "effort" / f"robust_lq__twin__{PAPER.box.paper_case().name}.csv").unlink()
    problems = check_run_folder(copy, required_files=files).problems
    assert problems == (f"effort/: no effort run robust_lq__twin__{PAPER.box.paper_case().name}.csv "
                        f"of comparison.json",)


def test_the_compare_summary_shows_both_peaks(doc, folder):
    from twin.paper.comparison.presentation import compare_summary
    from twin.presentation.summary import format_summary

    lines = format_summary(compare_summary(doc, folder=folder, seconds=1.0)).splitlines()
    assert "counts peak" in next(ln for ln in lines if ln.strip().startswith("design "))
    for name, d in doc["designs"].items():
        row = next(ln.split() for ln in lines if ln.split()[:1] == [name])
        counts = d["effort"]["paper_case"]["encoder_counts"]
        assert row[3] == f"{counts['peak_torque_nm']:.3g}" and (row[4] == "sat.") == counts["saturated"], row
    assert any(ln.split()[:1] == ["effort/"] for ln in lines)  # the effort runs' folder is listed


def test_the_backlash_closed_reference_run_differs_from_the_run_with_the_gap(doc):
    """The backlash cost's reference (the same twin, exact angles, slack hinge engaged) really closes the gap:
    its load angle departs from the run with the gap by more than half the gap's half-width, and its IAE
    differs (a reference run computed against itself would give zeros here)."""
    alpha = PAPER.plant.backlash
    for name, d in doc["designs"].items():
        b = d["backlash_sensitivity"]
        assert b["max_deviation_rad"] > 0.5 * alpha, (name, b)
        assert b["rms_deviation_rad"] > 0 and b["iae_backlash_closed"] != b["iae_with_backlash"], (name, b)


def test_the_pid_baseline_is_matched_certified_on_the_front_and_measured_against(doc, folder):
    """The PID, matched like the paper's designs: within the acceptance (3 %) of the budget on the twin, both
    certificates, its matched point on its front; each paper design's IAE set against it, the verdicts not."""
    pid = doc["designs"]["pid"]
    assert not pid["paper"] and abs(pid["twin_peak_torque_nm"] / doc["budget_nm"] - 1) <= PAPER.comparison.acceptance
    assert pid["certificate"]["status"] == "certified" and pid["certificate"]["bound"] is None  # no bound claimed
    front = doc["fronts"]["pid"]
    (matched,) = [p for p in front if p["matched"]]
    assert matched["W_e"] == pid["W_e"] and matched["status"] == "certified" and len(front) == 3
    over = doc["over_baselines"]["pid"]
    assert set(over) == set(paper_names())
    pid_wv = pid["effort"]["worst_vertex"]["exact_angles"]
    for name, r in over.items():
        iae = doc["designs"][name]["metrics"]["paper_case"]["iae"]
        assert r["iae_ratio_paper_case"] == iae / pid["metrics"]["paper_case"]["iae"]
        wv = doc["designs"][name]["effort"]["worst_vertex"]["exact_angles"]
        assert r["worst_vertex_at_equal_effort"] == all(
            not e["saturated"] and abs(e["peak_torque_nm"] / doc["budget_nm"] - 1) <= PAPER.comparison.acceptance
            for e in (wv, pid_wv))
    assert "Over the baseline `pid`" in (folder / "report.md").read_text()
    assert {v["controller"] for v in doc["verdicts"]} == {"hinf"}


#: The smallest comparison that runs every step of ``compare``: short runs, the smallest grids, the LMI family.
TINY = dataclasses.replace(
    Scenario(name="tiny"), duration=0.6,
    design=dataclasses.replace(DesignSpec(), grid_points=1, loop=LoopCertificateSpec(grid_points=2)),
    comparison=ComparisonSettings(synthesis="lmi", front_points=2, front_span=(0.5, 2.0), tuning_horizon=0.4,
                                  tolerance=0.02, twin_tolerance=0.025))


def test_compare_writes_every_matched_design_with_its_runs_and_counts_its_steps(tmp_path):
    """``compare``'s own folder (the tests above read reproduce's): every matched design, the PID baseline
    among them, in controllers.json with its twin runs at every case, and its progress counted to the total
    it announced, each item with its own time."""
    from twin.paper.comparison.folder import compare
    from twin.process.progress import Progress
    import io

    printed = io.StringIO()
    result = compare(TINY, tmp_path / "run", workers=1, progress=Progress(0, stream=printed))
    folder = result.path
    doc = json.loads((folder / "comparison.json").read_text())
    controllers = json.loads((folder / "controllers.json").read_text())
    assert set(controllers) == set(doc["designs"]) == {*paper_names(), "pid"}
    pid = doc["designs"]["pid"]
    assert controllers["pid"]["K"][0][4] == pid["W_e"] and controllers["pid"]["certified"]  # K_i = W_e / W_u
    for name in controllers:
        for case in TINY.box.cases():
            assert read_trajectory(folder / "trajectories" / f"{name}__twin__{case.name}.csv").t[-1] > 0.5
    lines = printed.getvalue().splitlines()
    n = comparison_steps(TINY)
    counted = [re.match(r"\[\s*(\d+)/(\d+)\] (.*) \((\d+\.\d\d) s\)$", line) for line in lines]
    assert all(counted) and len(counted) == n, lines  # every line an item, timed
    assert [int(m.group(1)) for m in counted] == list(range(1, n + 1))
    assert {int(m.group(2)) for m in counted} == {n}  # the total said from the start is the total counted
