"""``--design DIR/controllers.json``: stored designs run bit-identically; a misfit exits 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from twin.cli import main
from twin.runs.trajectory import read_trajectory

# the paper's run folder (tests/paper/conftest.py) is read, never written: one xdist group with the other
# files that read it (pyproject.toml)
pytestmark = pytest.mark.xdist_group("paper")


@pytest.fixture(scope="module")
def stored(paper_run):
    """The stored designs of the paper's reproduce (its matched set): the folder with controllers.json and
    scenario.toml."""
    folder, _ = paper_run
    return folder


def _simulate(stored, out, *extra) -> int:
    return main(["simulate", "--scenario", str(stored / "scenario.toml"), "--controller", "hinf",
                 "--plant", "reduced", "--case", "vertex2", "--out", str(out), *extra])


def test_a_stored_design_runs_bit_identically(stored, tmp_path, isolated):
    assert _simulate(stored, tmp_path / "fresh") == 0
    assert _simulate(stored, tmp_path / "stored", "--design", str(stored / "controllers.json")) == 0
    a = read_trajectory(tmp_path / "fresh" / "trajectories" / "hinf__reduced__vertex2.csv")
    b = read_trajectory(tmp_path / "stored" / "trajectories" / "hinf__reduced__vertex2.csv")
    np.testing.assert_array_equal(a.as_array(), b.as_array())
    written = json.loads((tmp_path / "stored" / "controllers.json").read_text())["hinf"]
    read = json.loads((stored / "controllers.json").read_text())["hinf"]
    assert read["certified"] and not written.pop("certified")  # its design-model certificate was not re-checked
    # the loop certificate is recomputed from the gains, its margins not (the run's own file carries the study's)
    assert read["loop_certificate"]["margins"] and written["loop_certificate"].pop("margins") is None
    read["loop_certificate"].pop("margins")
    assert written == {k: v for k, v in read.items() if k != "certified"}


@pytest.mark.parametrize("field, value, word", [
    ("state_names", ["theta_l", "theta_d", "omega_d", "omega_l", "z_d", "z_l", "int_e"], "state_names"),
    ("sample_time", 2e-3, "control_period"),
])
def test_a_design_that_does_not_fit_the_scenario_exits_2(stored, tmp_path, isolated, capsys, field, value,
                                                        word):
    data = json.loads((stored / "controllers.json").read_text())
    data["hinf"][field] = value
    bad = tmp_path / "controllers.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "run"
    assert _simulate(stored, out, "--design", str(bad)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--design" in err and f"hinf.{field}" in err and word in err
    assert not out.exists()


def test_a_missing_design_file_exits_2(stored, tmp_path, isolated, capsys):
    assert _simulate(stored, tmp_path / "run", "--design", str(tmp_path / "none.json")) == 2
    assert "--design" in capsys.readouterr().err


def _flipped(stored, tmp_path, **changes):
    """The stored controllers.json with hinf's integrator gain negated (and ``changes`` to its entry)."""
    data = json.loads((stored / "controllers.json").read_text())
    hinf = data["hinf"]
    i = hinf["state_names"].index("int_e")
    hinf["K"][0][i] = -hinf["K"][0][i]
    hinf.update(changes)
    path = tmp_path / "flipped.json"
    path.write_text(json.dumps(data))
    return path


def test_a_flipped_integrator_is_refused_naming_the_design_and_the_radius(stored, tmp_path, isolated, capsys):
    flipped = _flipped(stored, tmp_path)
    assert json.loads(flipped.read_text())["hinf"]["loop_certificate"]["ok"]  # the file still says certified
    out = tmp_path / "run"
    assert _simulate(stored, out, "--design", str(flipped)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "hinf.loop_certificate" in err and "spectral radius" in err
    radius = float(err.split("sampled spectral radius ")[1].split(" ")[0])
    assert radius > 1.0  # unstable, not merely short of the margin
    assert "--allow-uncertified" in err and not out.exists()
    # the refusal docs/designs.md shows (the matched hinf of the paper's scenario, flipped) is this line
    from pathlib import Path

    doc = (Path(__file__).parents[2] / "docs" / "designs.md").read_text()
    shown = next(line for line in doc.splitlines() if line.startswith("belt-twin simulate: error: --design"))
    assert shown == err.strip().replace(str(flipped), "flipped.json")
    assert main(["reproduce", "--scenario", str(stored / "scenario.toml"), "--design", str(flipped),
                 "--out", str(tmp_path / "paper"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "hinf.loop_certificate" in err and f"sampled spectral radius {radius:.6g}" in err
    assert not (tmp_path / "paper").exists()


def test_allow_uncertified_runs_it_flagged_in_the_summary_and_metrics(stored, tmp_path, isolated, capsys):
    flipped = _flipped(stored, tmp_path)
    out = tmp_path / "run"
    assert _simulate(stored, out, "--design", str(flipped), "--allow-uncertified") == 0
    printed = capsys.readouterr().out
    assert "design set: stored (--allow-uncertified)" in printed
    assert "hinf: W_e = " in printed and "NOT CERTIFIED: " in printed
    assert "loop certificate with friction FAILS" in printed
    # the summary's verdict says it too, and a reduced-model run's next step to a video is a twin run
    [verdict] = [line for line in printed.splitlines() if line.startswith("  FAILS  hinf  not certified: ")]
    assert "loop certificate with friction FAILS" in verdict, verdict
    assert "Next: belt-twin simulate --controller hinf --plant twin --case vertex2 (a video needs a twin run)" \
        in printed.splitlines()
    metrics = json.loads((out / "metrics.json").read_text())
    flags = metrics["design_set"]
    assert flags["source"] == "stored" and flags["allow_uncertified"] and not flags["certified"]
    checks = {c["check"]: c["holds"] for c in flags["designs"]["hinf"]["checks"]}
    assert checks == {"design_model": None, "loop_with_friction": False, "loop_without_friction": False,
                      "stored_loop_certificate": False}
    written = json.loads((out / "controllers.json").read_text())["hinf"]
    assert not written["certified"] and not written["loop_certificate"]["ok"]  # the recomputed, not the file's
    assert "NOT CERTIFIED" in (out / "report.md").read_text()


def test_a_stored_certificate_that_disagrees_with_the_gains_is_its_own_error(stored, tmp_path, isolated, capsys):
    data = json.loads((stored / "controllers.json").read_text())
    data["hinf"]["loop_certificate"]["ok"] = False  # the gains are certified; the file says otherwise
    bad = tmp_path / "controllers.json"
    bad.write_text(json.dumps(data))
    assert _simulate(stored, tmp_path / "run", "--design", str(bad)) == 2
    err = capsys.readouterr().err
    assert "hinf.loop_certificate" in err and "recomputed" in err and "ok = False" in err
    # a stored radius off by more than the tolerance is a disagreement too; within it, agreement
    from twin.design.stored_designs import RADIUS_RTOL
    for scale, code in ((1 + 10 * RADIUS_RTOL, 2), (1 + RADIUS_RTOL / 10, 0)):
        data = json.loads((stored / "controllers.json").read_text())
        data["hinf"]["loop_certificate"]["checks"][0]["spectral_radius"] *= scale
        bad.write_text(json.dumps(data))
        assert _simulate(stored, tmp_path / f"run{code}", "--design", str(bad)) == code
    assert "spectral radius" in capsys.readouterr().err


def test_reproduce_flags_an_allowed_uncertified_design_in_its_summary(stored, tmp_path):
    """The summary reproduce prints for a stored set run with --allow-uncertified (the run itself: simulate's)."""
    from twin.paper.design_set import resolve_designs
    from twin.paper.reproduce import ReproduceResult, reproduce_summary
    from twin.presentation.summary import format_summary
    from twin.scenario import load_scenario

    scenario = load_scenario(stored / "scenario.toml")
    designs = resolve_designs(scenario, stored=_flipped(stored, tmp_path), allow_uncertified=True)
    assert designs.uncertified == ["hinf", "hinf_backlash", "robust_lq"]  # no design-model certificate re-checked
    assert [c.name for c in designs.failed_checks("hinf_backlash")] == ["design_model"]  # their loops hold
    text = format_summary(reproduce_summary(ReproduceResult(
        path=tmp_path, runs=0, seconds=0.0, paper_case="vertex1", verdicts=(), metrics={}, designs=designs)))
    assert "design set: stored (--allow-uncertified)" in text and "hinf: W_e = " in text
    assert "NOT CERTIFIED: " in text and "loop certificate with friction FAILS" in text
    # the others' loops hold, but their design-model certificates are not recomputed: not certified
    assert "hinf_backlash: W_e = " in text and "design-model certificate not run: not recomputed" in text


def test_a_loop_failure_outside_the_spectral_checks_still_uncertifies(stored, tmp_path):
    """``certified`` is the loop certificate's own ``ok`` too, not only the radii split by friction."""
    import dataclasses as dc

    from twin.paper.design_set import resolve_designs
    from twin.design.design_set import DesignSet, design_checks
    from twin.scenario import load_scenario

    designs = resolve_designs(load_scenario(stored / "scenario.toml"), ["robust_lq"],
                              stored=stored / "controllers.json")
    d = designs.designs["robust_lq"]
    assert [c.holds for c in design_checks(d)] == [None, True, True, True]
    failing = dc.replace(d, loop_certificate=dc.replace(d.loop_certificate, failures=("a margin check",)))
    checks = design_checks(failing)
    assert [c.holds for c in checks] == [None, True, True, False, True] and checks[3].detail == "a margin check"
    assert DesignSet("stored", {"robust_lq": failing}).uncertified == ["robust_lq"]


def test_a_stored_design_model_certificate_is_not_run_never_holds(stored, tmp_path):
    """Not recomputed, so "not run" (the file's word shown), and the design is not certified."""
    import dataclasses as dc

    from twin.paper.design_set import resolve_designs
    from twin.design.design_set import design_checks
    from twin.scenario import load_scenario

    designs = resolve_designs(load_scenario(stored / "scenario.toml"), ["robust_lq"],
                              stored=stored / "controllers.json")
    d = designs.designs["robust_lq"]
    model = design_checks(d)[0]
    assert model.holds is None and model.line == ("design-model certificate not run: not recomputed; "
                                                  "the file's word was ok")
    assert designs.uncertified == ["robust_lq"] and not d.to_dict()["certified"]
    said_not_ok = dc.replace(d, entry={**d.entry, "certificate": {**d.entry["certificate"], "ok": False,
                                                                  "failures": []}})
    model = design_checks(said_not_ok)[0]
    assert model.holds is None and model.detail == "not recomputed; the file's word was not ok, no failure named"
    none = dc.replace(d, entry={k: v for k, v in d.entry.items() if k != "certificate"})
    assert design_checks(none)[0].detail == "not recomputed; the file records no certificate"


def test_the_report_says_certified_only_of_a_design_whose_every_check_holds(stored, tmp_path):
    """report.md's Controllers table: the design's word, not the design-model certificate's ``ok``."""
    from twin.paper.design_set import resolve_designs
    from twin.paper.report import controllers_section
    from twin.scenario import load_scenario

    designs = resolve_designs(load_scenario(stored / "scenario.toml"), stored=_flipped(stored, tmp_path),
                              allow_uncertified=True)
    controllers = {n: d.to_dict() for n, d in designs.designs.items()}
    assert controllers["hinf"]["certificate"]["ok"]  # the file's word: what the table used to print
    rows = {line.split("|")[1].strip(): line.split("|") for line in controllers_section(controllers, designs)[2:]}
    cell = rows["hinf"][5].strip()
    assert cell.startswith("NOT CERTIFIED: ") and "loop certificate with friction FAILS" in cell
    assert "design-model certificate not run" in cell
    assert "(as stored, not recomputed)" in rows["hinf"][6]  # the fastest pole: the file's, said so


@pytest.mark.parametrize("change, field, value", [
    (lambda e: e.update(K="abc"), "hinf.K", "'abc'"),
    (lambda e: e["K"][0].__setitem__(0, "x"), "hinf.K", "'x'"),
    (lambda e: e.pop("spec"), "hinf.spec", "None"),
    (lambda e: e["spec"].update(W_e="big"), "hinf.spec.W_e", "'big'"),
    (lambda e: e.update(velocity_filter_time_constant="slow"), "hinf.velocity_filter_time_constant", "'slow'"),
])
def test_a_stored_entry_of_bad_values_exits_2_in_one_line(stored, tmp_path, isolated, capsys, change, field,
                                                          value):
    data = json.loads((stored / "controllers.json").read_text())
    change(data["hinf"])
    bad = tmp_path / "controllers.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "run"
    assert _simulate(stored, out, "--design", str(bad)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--design {bad}: {field} = " in err and value in err and "expected" in err
    assert not out.exists()


def test_allow_uncertified_without_design_is_refused(stored, tmp_path, isolated, capsys):
    out = tmp_path / "run"
    assert _simulate(stored, out, "--allow-uncertified") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--allow-uncertified = True: expected --design FILE" in err
    assert not out.exists()
    assert main(["reproduce", "--scenario", str(stored / "scenario.toml"), "--allow-uncertified",
                 "--out", str(tmp_path / "paper"), "--quiet"]) == 2
    assert "--allow-uncertified" in capsys.readouterr().err and not (tmp_path / "paper").exists()
