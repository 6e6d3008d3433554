"""``belt-twin reproduce`` and ``simulate``: the run-folder contract, repeatability, the physics of the runs."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

from controllers.registry import controller_names, paper_names
from twin.cli import main
from twin.paper.figures import PAPER_FIGURES
from twin.paper.comparison.study import comparison_steps
from twin.paper.reproduce import CASES_FIGURE, MISMATCH_FIGURE, reproduce
from twin.process.progress import Progress
from twin.plant.builder import backlash_penetration_bound
from twin.runs.folder import CONTROLLER_KEYS, VERTEX_KEYS, check_run_folder, read_metrics
from twin.runs.trajectory import TRAJECTORY_COLUMNS, read_trajectory
from twin.scenario import Scenario, load_scenario, save_scenario
from controllers.spec import DesignSpec, LoopCertificateSpec
from twin.scenario.comparison_settings import ComparisonSettings
from support.paper_run import PAPER, PROGRESS

# its fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("paper")  # with test_comparison.py: one reproduce for both

FIGURES = tuple(f.filename for f in PAPER_FIGURES) + (CASES_FIGURE, MISMATCH_FIGURE)


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    home = tmp_path_factory.mktemp("home")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HOME", str(home))
        yield home


@pytest.fixture(scope="module")
def run_dir(paper_run):
    out, result = paper_run
    assert result.path == out.resolve() or result.path == out
    return out, result


def test_the_scenario_is_the_default_but_for_the_fronts():
    default = Scenario()
    assert dataclasses.replace(PAPER, comparison=default.comparison) == default
    assert dataclasses.replace(PAPER.comparison, front_points=default.comparison.front_points,
                               front_span=default.comparison.front_span) == default.comparison


def test_the_readmes_and_the_docs_paper_numbers_are_a_fresh_runs(run_dir):
    """Every number the README and docs/reproduce.md quote about the paper's claims and the paper's case is
    this run's: ``python -m twin.paper.headline RUN README.md docs/reproduce.md docs/comparison.md
    docs/controllers.md`` after a ``reproduce`` is
    what makes this pass again."""
    from pathlib import Path

    from twin.paper import headline

    run_dir, result = run_dir
    report = headline.block_of((run_dir / "report.md").read_text(), "report.md")
    lmi = json.loads((run_dir / "comparison.json").read_text())["lmi_family"]["claim_1"]
    assert report == headline.headline_markdown(result.verdicts, lmi)
    assert report.count("\n") == 3  # the three claims
    root = Path(__file__).resolve().parents[2]
    assert headline.block_of((root / "README.md").read_text(), "README.md") == report
    # docs/reproduce.md quotes the same list and the step metrics at the paper's case, both this run's
    doc = (root / "docs" / "reproduce.md").read_text()
    assert headline.block_of(doc, "docs/reproduce.md") == report
    table = headline.METRICS_MARKERS.block_of((run_dir / "report.md").read_text(), "report.md")
    assert table == headline.paper_case_metrics_markdown(result.metrics, result.paper_case)
    assert headline.METRICS_MARKERS.block_of(doc, "docs/reproduce.md") == table
    assert len(table.splitlines()) == 2 + 2 * 3  # header, rule, three designs on two plants
    # docs/comparison.md quotes the comparison's table of both families at equal effort
    families = headline.FAMILIES_MARKERS.block_of((run_dir / "report.md").read_text(), "report.md")
    assert headline.FAMILIES_MARKERS.block_of((root / "docs" / "comparison.md").read_text()) == families
    assert headline.FAMILIES_MARKERS.block_of((root / "docs" / "controllers.md").read_text()) == families
    assert len(families.splitlines()) == 2 + 2 * 3  # the LMI gain and the refined one of each paper design
    # and the comparison's table of the matched designs (the PID baseline among them)
    matched = headline.MATCHED_MARKERS.block_of((run_dir / "report.md").read_text(), "report.md")
    assert headline.MATCHED_MARKERS.block_of((root / "docs" / "comparison.md").read_text()) == matched
    assert [row.split("|")[1].strip() for row in matched.splitlines()[2:]] == [*paper_names(), "pid"]
    # docs/controllers.md quotes the matched designs' margins, every record of comparison.json's in its cells
    margins = headline.MARGINS_MARKERS.block_of((run_dir / "report.md").read_text(), "report.md")
    assert headline.MARGINS_MARKERS.block_of((root / "docs" / "controllers.md").read_text()) == margins
    designs = json.loads((run_dir / "comparison.json").read_text())["designs"]
    rows = {row.split("|")[1].strip(" `"): [c.strip() for c in row.split("|")[2:-1]] for row in margins.splitlines()[2:]}
    assert list(rows) == [*paper_names(), "pid"]
    for name, cells in rows.items():
        records = designs[name]["certificate"]["margins"]
        assert len(cells) == 3 * len(records) == 6  # rest, with and without friction
        for k, m in enumerate(records):
            disk, gain, delay = cells[3 * k: 3 * k + 3]
            assert float(disk.split(" dB")[0]) == pytest.approx(m["disk_gain_margin_db"], rel=5e-3)
            assert disk.endswith(f", {m['disk_worst_point']})") and f"`alpha` " in disk
            assert gain.startswith("x") and gain.endswith(f" ({m['gain_worst_point']})")
            assert float(gain[1:].split()[0]) == pytest.approx(m["gain_margin"], rel=5e-3)
            assert delay.endswith(f" ({m['tolerated_delay_samples']}; {m['delay_worst_point']})")
            assert float(delay.split()[0]) == pytest.approx(m["delay_margin_samples"], rel=5e-3)


def test_the_progress_counts_to_the_steps_it_announces_and_names_them(run_dir):
    _, result = run_dir
    lines = PROGRESS.getvalue().splitlines()
    n_comparison, n_designs = comparison_steps(PAPER), len(paper_names())
    total = n_comparison + n_designs + result.runs
    assert result.runs == n_designs * 4 * 2  # the summary's "24 runs": designs x cases x plants
    assert lines[0] == (f"reproduce: {total} steps: the fair comparison's {n_comparison} (matching, twin runs, "
                        f"backlash, fronts), then {n_designs} designs and {result.runs} runs")
    counted = [re.match(r"\[\s*(\d+)/(\d+)\] (.*)$", line) for line in lines[1:]]
    assert all(counted) and [int(m.group(1)) for m in counted] == list(range(1, total + 1)), lines
    assert {int(m.group(2)) for m in counted} == {total}
    # a step with work of its own shows its time, never a "(0.00 s)" that measured nothing
    times = [re.search(r"\((\d+\.\d\d) s\)$", m.group(3)) for m in counted]
    assert all(float(t.group(1)) > 0 for t in times if t), lines
    assert sum(t is None for t in times) == n_designs + sum("(the fair comparison's run)" in m.group(3)
                                                            for m in counted)


def test_the_run_folder_holds_the_whole_contract(run_dir):
    run_dir, _ = run_dir
    check = check_run_folder(run_dir, required_figures=FIGURES, min_trajectories=24)
    assert check.ok, check.problems
    names = sorted(p.name for p in (run_dir / "trajectories").iterdir())
    expected = sorted(f"{c}__{p}__{k}.csv" for c in ("hinf", "hinf_backlash", "robust_lq")
                      for p in ("twin", "reduced")
                      for k in ("vertex1", "vertex2", "vertex3", "vertex4"))
    assert names == expected  # each case once: the paper's case is vertex1
    contents = [(run_dir / "trajectories" / n).read_bytes() for n in names]
    assert len(set(contents)) == len(contents)  # no run written twice
    header = (run_dir / "trajectories" / names[0]).read_text().splitlines()[0]
    assert tuple(header.split(",")) == TRAJECTORY_COLUMNS
    controllers = json.loads((run_dir / "controllers.json").read_text())
    assert list(controllers) == ["hinf", "hinf_backlash", "robust_lq"]
    for name, record in controllers.items():
        assert set(CONTROLLER_KEYS) <= set(record)
        # the matched hinf is designed from no friction to the linearized one: 4 + 4 vertices
        assert len(record["vertices"]) == (8 if name == "hinf" else 4)
        assert all(set(VERTEX_KEYS) <= set(v) for v in record["vertices"])
        assert record["certificate"]["ok"] is True
    named = json.loads((run_dir / "metrics.json").read_text())["design_set"]  # the design set that ran
    assert named["source"] == "matched" and named["certified"]
    assert {n: d["W_e"] for n, d in named["designs"].items()} == {n: r["spec"]["W_e"] for n, r in controllers.items()}
    report = (run_dir / "report.md").read_text()
    assert "## Designs" in report and "Design set `matched`" in report
    for fig in FIGURES:
        assert f"figures/{fig}" in report
    verdicts = [line for line in report.splitlines() if line.startswith("- **")
                and (": holds. Tested: " in line or ": does not hold. Tested: " in line)]
    assert len(verdicts) == 6  # three claims on two plants
    assert all("`hinf` on the " in line and "at vertex1 (the paper's case)" in line for line in verdicts)
    assert "## Fair comparison" in report and (run_dir / "comparison.json").is_file()
    assert (run_dir / "figures" / "front_iae_torque.png").is_file()
    assert not [p for p in run_dir.parent.iterdir() if p.name.startswith(".")]  # no leftovers


def test_the_effort_runs_are_in_the_run_folder_at_the_budget(run_dir):
    run_dir, _ = run_dir
    doc = json.loads((run_dir / "comparison.json").read_text())
    budget = Scenario().comparison.budget_fraction * Scenario().plant.torque_limit
    names = sorted(p.name for p in (run_dir / "effort").iterdir())
    assert names == sorted(f"{c}__twin__{k}.csv" for c in (*paper_names(), "pid")  # the PID baseline's too
                           for k in ("vertex1", "vertex2", "vertex3", "vertex4"))
    assert set(doc["over_baselines"]) == {"pid"} and "pid" not in json.loads((run_dir / "controllers.json").read_text())
    for name, d in doc["designs"].items():
        traj = read_trajectory(run_dir / "effort" / f"{name}__twin__vertex1.csv")
        assert float(np.abs(traj.tau).max()) == pytest.approx(budget, rel=0.03), name
        assert d["effort"]["paper_case"]["exact_angles"]["peak_torque_nm"] == float(np.abs(traj.tau).max())
        # the runs the paper's claims are judged on read the encoder counts: their peak is recorded beside
        if name not in json.loads((run_dir / "controllers.json").read_text()):
            continue  # the PID baseline: compared, not in reproduce's design set (no trajectories/ of its own)
        counts = read_trajectory(run_dir / "trajectories" / f"{name}__twin__vertex1.csv")
        assert d["effort"]["paper_case"]["encoder_counts"]["peak_torque_nm"] == float(np.abs(counts.tau).max())
    report = (run_dir / "report.md").read_text()
    assert "these runs read the encoder counts and peak at `hinf`" in report and "not at equal effort" in report


def test_a_folder_of_other_designs_says_its_fair_comparison_is_of_the_matched_ones(run_dir):
    """With the hand or stored set run, the comparison's section and files are labelled as of the matched
    designs, and the sentence on ``trajectories/`` as the same designs appears only for the matched set."""
    from twin.paper.reproduce import NOT_THE_DESIGNS_RUN, SUMMARY_FILES, other_designs_fair_section, summary_files
    from twin.design.design_set import HAND, MATCHED, DesignSet

    run_dir, _ = run_dir
    same = "The same designs with encoder counts (`trajectories/`) peak higher"
    assert same in (run_dir / "report.md").read_text()  # the matched set: they are the same designs
    doc = json.loads((run_dir / "comparison.json").read_text())
    hand = DesignSet(HAND, {})
    section = other_designs_fair_section(doc, hand)
    assert section[0] == "## Fair comparison (of the effort-matched designs, not of the designs run)"
    assert "design set `hand`" in section[2] and "`comparison.json` and `effort/` are " in section[2]
    assert not any(same in line for line in section) and "Verdicts at equal effort:" in section
    assert summary_files(DesignSet(MATCHED, {})) == SUMMARY_FILES
    said = {f.relpath: f.what for f in summary_files(hand)}
    assert said["comparison.json"].endswith(NOT_THE_DESIGNS_RUN) and said["effort"].endswith(NOT_THE_DESIGNS_RUN)
    assert not said["trajectories"].endswith(NOT_THE_DESIGNS_RUN)


def test_compares_backlash_iae_cell_carries_its_own_sign(run_dir):
    """``compare``'s table: a gap that lowers the IAE reads ``-0.1 %``, never ``+-0.1 %``."""
    from twin.paper.comparison.presentation import compare_summary

    run_dir, _ = run_dir
    doc = json.loads((run_dir / "comparison.json").read_text())
    doc["designs"]["hinf"]["backlash_sensitivity"]["iae_increase_pct"] = -0.1
    doc["designs"]["robust_lq"]["backlash_sensitivity"]["iae_increase_pct"] = 2.0
    rows = {r[0]: r for r in compare_summary(doc, folder=run_dir, seconds=1.0).table.rows}
    assert rows["hinf"][7] == "-0.1 %" and rows["robust_lq"][7] == "+2.0 %"


#: Short runs and the smallest grids: the determinism of the whole pipeline, at a tenth of the paper run's cost.
TINY = dataclasses.replace(
    Scenario(name="tiny"), duration=0.6,
    design=dataclasses.replace(DesignSpec(), grid_points=1, loop=LoopCertificateSpec(grid_points=2)),
    comparison=ComparisonSettings(synthesis="lmi", baselines=False, front_points=2, front_span=(0.5, 2.0),
                                  tuning_horizon=0.4, tolerance=0.02, twin_tolerance=0.025))


def test_rerunning_the_saved_scenario_gives_identical_files(tmp_path, home):
    first = reproduce(TINY, tmp_path / "first", progress=Progress(0, enabled=False)).path
    scenario = load_scenario(first / "scenario.toml")
    again = reproduce(scenario, tmp_path / "again", progress=Progress(0, enabled=False)).path
    for name in ("metrics.json", "comparison.json", "controllers.json", "mismatch.json"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
    assert read_metrics(again / "metrics.json") == read_metrics(first / "metrics.json")
    # baselines = false: the PID is neither matched nor measured against
    doc = json.loads((first / "comparison.json").read_text())
    assert "pid" in controller_names() and "pid" not in doc["designs"] and not doc["over_baselines"]
    assert sorted(p.name for p in (first / "effort").iterdir()) == sorted(
        f"{c}__twin__{k}.csv" for c in paper_names() for k in ("vertex1", "vertex2", "vertex3", "vertex4"))


def test_every_controller_settles_at_the_papers_case_on_both_plants(run_dir):
    run_dir, _ = run_dir
    metrics = read_metrics(run_dir / "metrics.json")
    for key, m in metrics.items():
        if key.case == "vertex1":
            assert m.settled, key
            assert abs(m.steady_state_error_rad) < 0.02 * Scenario().reference, key


def test_torque_within_the_limit_and_backlash_within_the_gap(run_dir):
    run_dir, _ = run_dir
    plant = Scenario().plant
    alpha, limit = plant.backlash, plant.torque_limit
    tr = plant.transmission
    for csv in (run_dir / "trajectories").iterdir():
        traj = read_trajectory(csv)
        assert np.max(np.abs(traj.tau)) <= limit * (1 + 1e-12), csv.name
        if "__twin__" in csv.name:
            impact = float(np.max(np.abs(traj.omega_d)) / tr.g_di + tr.g_il * np.max(np.abs(traj.omega_l)))
            # contact torque at the idler: at most twice the motor's, reflected (documented margin)
            bound = backlash_penetration_bound(plant=plant, impact_speed=impact, contact_torque=2 * limit * tr.g_di)
            assert np.max(np.abs(traj.backlash_angle)) <= alpha + bound, csv.name
            assert np.max(np.abs(traj.backlash_angle)) > 0.9 * alpha, csv.name  # the gap was crossed
        else:
            assert np.max(np.abs(traj.backlash_angle)) <= alpha * (1 + 1e-12), csv.name


def test_the_terminal_summary_names_verdicts_metrics_and_files(run_dir):
    from twin.presentation.summary import format_summary
    from twin.paper.reproduce import reproduce_summary

    run_dir, result = run_dir
    text = format_summary(reproduce_summary(result))
    assert "\x1b" not in text
    lines = text.splitlines()
    verdicts = [ln for ln in lines if ln.startswith(("  holds ", "  FAILS "))]
    assert len(verdicts) == len(result.verdicts) == 6
    for line, v in zip(verdicts, result.verdicts):
        assert line.split()[0] == ("holds" if v.holds else "FAILS") and line.split()[1] == v.controller
    table = lines[lines.index("Key metrics at vertex1") + 3:][:6]  # title, header, rule, six rows
    assert [row.split()[:2] for row in table] == [[c, p] for c in ("hinf", "hinf_backlash", "robust_lq")
                                                    for p in ("twin", "reduced")]
    m = result.metrics[next(k for k in result.metrics if k.case == "vertex1" and k.controller == "hinf")]
    assert f"{m.settling_time_s:.3g}" in table[0]
    assert any(line.split()[:1] == ["report.md"] for line in lines)
    assert lines[-1] == f"Next: belt-twin review {result.path}"


def test_simulate_writes_one_run(tmp_path, home):
    scenario = tmp_path / "short.toml"
    save_scenario(Scenario(duration=1.0), scenario)
    out = tmp_path / "one"
    assert main(["simulate", "--scenario", str(scenario), "--controller", "robust_lq",
                 "--plant", "reduced", "--case", "vertex2", "--out", str(out)]) == 0
    check = check_run_folder(out, min_figures=0)
    assert check.ok, check.problems
    assert [p.name for p in (out / "trajectories").iterdir()] == ["robust_lq__reduced__vertex2.csv"]


@pytest.mark.parametrize("args, message", [
    (["simulate", "--controller", "mpc", "--plant", "twin", "--case", "vertex1"],
     "--controller = 'mpc': expected one of hinf, hinf_backlash, robust_lq, pid"),
    (["simulate", "--controller", "hinf", "--plant", "real", "--case", "vertex1"],
     "plant = 'real': expected one of twin, reduced"),
    (["simulate", "--controller", "hinf", "--plant", "twin", "--case", "vertex9"],
     "--case = 'vertex9': expected one of vertex1, vertex2, vertex3, vertex4"),
    (["reproduce", "--scenario", "missing.toml"], "scenario = 'missing.toml': expected an existing TOML file"),
])
def test_bad_arguments_exit_2_and_leave_nothing(args, message, tmp_path, capsys, monkeypatch, home):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert main(args + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_bad_scenario_value_and_unwritable_folder_exit_2(tmp_path, capsys, home):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nK_L = -1.0\n")
    out = tmp_path / "out"
    assert main(["reproduce", "--scenario", str(bad), "--out", str(out)]) == 2
    assert "plant.K_L = -1.0: expected a finite number > 0" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["reproduce", "--out", str(blocker / "run")]) == 2
    assert "--out" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "file"]
