"""``belt-twin validate``: the run folder, executor independence, the consistency gate, exit codes, resume."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support.checkout import belt_twin_argv, checkout_env
from twin.cli import main
from twin.design.design_set import hand_designs
from twin.runs.folder import check_run_folder
from twin.scenario import load_scenario
from twin.validation.budget import TASK_GROUPS
from twin.validation.run import VALIDATION_FILE, validate

# its module-scoped fixtures are built once: the file runs on one xdist worker (pyproject.toml), but for
# the wrong-reduced-model test, which needs only the cheap ``home``
pytestmark = pytest.mark.xdist_group("validation_cli")

SAMPLES = 8
MATCHED = """
name = "tiny"
duration = 0.15
"""
TINY = MATCHED + f"""
[comparison]
reproduce_designs = "hand"

[validation.monte_carlo]
samples = {SAMPLES}
seed = 3
chunk_size = 1
fault_samples = [5]
"""
RESULTS = 3 * 4 + len(TASK_GROUPS) + SAMPLES  # consistency pairs, budget groups, samples


def _scenario_file(folder: Path, text: str = TINY) -> Path:
    path = folder / "scenario.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """A temporary HOME for the module (Rerun writes under it); the environment restored after."""
    home = tmp_path_factory.mktemp("home")
    saved = {k: os.environ.get(k) for k in ("HOME", "XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME")}
    os.environ["HOME"] = str(home)
    for var in ("XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME"):
        os.environ[var] = str(home / var.lower())
    yield home
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="module")
def runs(home, tmp_path_factory):
    """The tiny scenario validated with the local pool at 1 and 2 workers and on a Dask local cluster."""
    folder = tmp_path_factory.mktemp("validate")
    scenario = load_scenario(_scenario_file(folder))
    designs = hand_designs(scenario)  # what the command runs for this scenario: the hand-weighted set
    out = {}
    for label, kw in (("local1", dict(workers=1)), ("local2", dict(workers=2)),
                      ("dask", dict(executor="dask", workers=2))):
        out[label] = validate(scenario, folder / label, designs=designs, **kw)
    return out


def test_the_run_folder_is_complete(runs):
    path = runs["local2"].path
    check = check_run_folder(path, required_files=("scenario.toml", "controllers.json", "metrics.json",
                                                   "session.rrd", "report.md", VALIDATION_FILE), min_figures=3)
    assert check.ok, check.problems
    doc = json.loads((path / VALIDATION_FILE).read_text())
    assert doc["monte_carlo"]["samples"] == SAMPLES and len(doc["monte_carlo"]["records"]) == SAMPLES
    assert {e["name"] for e in doc["budget"]["entries"]} >= {"all", "lugre", "physical_backlash", "sampling"}
    assert "## Verdicts" in (path / "report.md").read_text()
    assert runs["local2"].computed == RESULTS and runs["local2"].resumed == 0
    controllers = json.loads((path / "controllers.json").read_text())
    assert doc["design_set"]["source"] == "hand"  # the scenario says so
    assert {n: d["W_e"] for n, d in doc["design_set"]["designs"].items()} == {
        n: e["spec"]["W_e"] for n, e in controllers.items()}
    assert doc["design_set"]["designs"]["hinf"]["certified"] is False  # the hand hinf relies on friction
    assert json.loads((path / "metrics.json").read_text())["design_set"] == doc["design_set"]


def test_the_statistics_answer_from_the_records(runs):
    from scipy.stats import binomtest

    path = runs["local1"].path
    doc = json.loads((path / VALIDATION_FILE).read_text())
    stats, limit = doc["statistics"], doc["thresholds"]["mismatch_max_rad"]
    assert (stats["samples"], stats["threshold_rad"], stats["sampling"]) == (SAMPLES, limit, "random")
    for name in doc["controllers"]:
        mismatches = [r["controllers"][name]["mismatch"] for r in doc["monte_carlo"]["records"]]
        k = sum(1 for g in mismatches if g is None or g["max_rad"] > limit)  # the diverged fault sample counts
        e = stats["controllers"][name]["max_rad"]["exceedance"]
        ci = binomtest(k, SAMPLES).proportion_ci(confidence_level=0.95, method="exact")
        assert (e["exceedances"], e["samples"], e["low"], e["high"]) == (k, SAMPLES, ci.low, ci.high) and k >= 1
        assert stats["controllers"][name]["max_rad"]["unmeasured"] == sum(g is None for g in mismatches)
        median = stats["controllers"][name]["rms_rad"]["quantiles"][0]
        assert median["q"] == 0.5 and median["estimate"] in [g["rms_rad"] for g in mismatches if g]
    report = (path / "report.md").read_text()
    assert "### The answer, with its confidence" in report and "Clopper-Pearson" in report


def test_same_seed_same_validation_json_whatever_the_executor(runs):
    files = {k: (r.path / VALIDATION_FILE).read_bytes() for k, r in runs.items()}
    assert files["local1"] == files["local2"] == files["dask"]
    assert len({r.exit_code for r in runs.values()}) == 1


def test_consistency_passes_on_the_nominal_scenario(runs):
    doc = json.loads((runs["local1"].path / VALIDATION_FILE).read_text())
    assert doc["consistency"]["passed"] and not doc["consistency"]["problems"]
    verdicts = {v["check"]: v for v in doc["verdicts"] if v["check"].startswith("consistency")}
    assert verdicts["consistency.linearization"]["holds"] and verdicts["consistency.closed_loop"]["holds"]
    assert verdicts["consistency.linearization"]["value"] < 1e-3  # measured: 5e-4, the integrator's error
    assert doc["exit_code"] == (0 if all(v["holds"] for v in doc["verdicts"]) else 1)


def test_the_faulty_sample_is_listed_failed_and_the_others_complete(runs):
    doc = json.loads((runs["local1"].path / VALIDATION_FILE).read_text())
    failures = doc["monte_carlo"]["summary"]["failures"]
    diverged = {f["controller"] for f in failures if f["sample"] == 5 and f["status"] == "diverged"}
    assert diverged == set(doc["controllers"])
    assert all(f["parameters"]["K_L"] > 1e6 for f in failures if f["sample"] == 5)
    statuses = {r["index"]: r["controllers"]["robust_lq"]["twin"]["status"] for r in doc["monte_carlo"]["records"]}
    assert [i for i, s in statuses.items() if s == "diverged"] == [5]
    assert doc["exit_code"] == 1  # a failed sample exceeds the default failed_fraction = 0


@pytest.mark.xdist_group("wrong_reduced_model")  # not of `runs`: free to go to the other worker
def test_a_wrong_reduced_model_fails_the_consistency_with_exit_1(home, tmp_path, capsys):
    """On the matched designs (the default design set; of the LMI family, which is matched at a third of
    the refined family's cost: the refined family's matching has its own tests, tests/paper); the sections
    it skips are "not run"."""
    scenario = _scenario_file(tmp_path, MATCHED + '\n[comparison]\nsynthesis = "lmi"\n'
                              + "\n[validation]\nreduced_K_L_scale = 1.05\n")
    out = tmp_path / "wrong"
    code = main(["validate", "--scenario", str(scenario), "--out", str(out), "--workers", "2", "--quiet"])
    assert code == 1
    doc = json.loads((out / VALIDATION_FILE).read_text())
    assert not doc["consistency"]["passed"] and doc["budget"] is None and doc["monte_carlo"] is None
    assert doc["statistics"] is None
    lin = {v["check"]: v for v in doc["verdicts"]}["consistency.linearization"]
    assert not lin["holds"] and lin["value"] > 0.02  # a 5 % stiffer belt: A off by ~5 %
    assert "Not run: the consistency check failed." in (out / "report.md").read_text()
    printed = capsys.readouterr().out
    assert printed.startswith("belt-twin validate: a threshold is exceeded (exit code 1)")
    assert re.search(r"^  FAILS +all +consistency\.linearization: ", printed, flags=re.M)  # one line per verdict
    skipped = [v for v in doc["verdicts"] if v["check"] in ("mismatch.max", "monte_carlo.failed")]
    assert len(skipped) == 2 * 3 and all(v["holds"] is None and v["outcome"] == "not run" for v in skipped)
    assert re.search(r"^  not run +hinf +monte_carlo\.failed: not run: the consistency check failed", printed,
                     flags=re.M)
    controllers = json.loads((out / "controllers.json").read_text())
    assert doc["design_set"]["source"] == "matched" and doc["design_set"]["certified"]
    for name, d in doc["design_set"]["designs"].items():
        assert d["W_e"] == controllers[name]["spec"]["W_e"] != 4.0  # matched, not the hand weight
    assert "design set: matched" in printed and "hinf: W_e = " in printed
    assert f"Files in {out}" in printed and "  validation.json  " in printed


@pytest.mark.parametrize("args, message", [
    (["--workers", "0"], "--workers = 0: expected a whole number of workers >= 1"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler = 'tcp://127.0.0.1:1': expected no scheduler"),
    (["--samples", "-1"], "--samples = -1: expected a whole number >= 0"),
    (["--samples", "64", "--until-decided"], "--samples = 64: expected no --samples with --until-decided"),
])
def test_bad_input_is_exit_2_and_leaves_nothing(home, tmp_path, capsys, args, message):
    out = tmp_path / "out"
    code = main(["validate", "--scenario", str(_scenario_file(tmp_path)), "--out", str(out), "--quiet", *args])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_no_samples_is_a_monte_carlo_not_run_never_holds(home, tmp_path, capsys):
    out = tmp_path / "none"
    code = main(["validate", "--scenario", str(_scenario_file(tmp_path)), "--samples", "0", "--out", str(out),
                 "--workers", "2", "--quiet"])
    doc = json.loads((out / VALIDATION_FILE).read_text())
    mc = [v for v in doc["verdicts"] if v["check"] == "monte_carlo.failed"]
    assert len(mc) == 3 and all(v["holds"] is None and v["outcome"] == "not run" for v in mc)
    assert doc["not_run"] == ["monte_carlo.failed"]
    assert code == doc["exit_code"] == (0 if all(v["holds"] is not False for v in doc["verdicts"]) else 1)
    printed = capsys.readouterr().out
    assert not re.search(r"^  holds +\S+ +monte_carlo\.failed", printed, flags=re.M)
    assert re.search(r"^  not run +hinf +monte_carlo\.failed: not run: 0 samples", printed, flags=re.M)
    report = (out / "report.md").read_text()
    if code == 0:  # the headline says what did not run
        assert "every threshold that ran holds, not run: monte_carlo.failed" in printed.splitlines()[0]
        assert "**PASS of what ran** (exit code 0); not run: monte_carlo.failed. " in report
    assert "**PASS**" not in report
    assert "Not run: 0 samples" in report
    for s in doc["monte_carlo"]["summary"]["controllers"].values():  # of no sample: null, not 0
        assert s["samples"] == 0 and s["failed"] is None and s["failed_fraction"] is None
    assert doc["statistics"] is None  # no answer of no sample


def test_a_bad_validation_setting_is_exit_2(home, tmp_path, capsys):
    scenario = _scenario_file(tmp_path, TINY.replace("seed = 3", "seed = 3\nbacklash_pct = 150.0"))
    assert main(["validate", "--scenario", str(scenario), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "validation.monte_carlo.backlash_pct = 150.0: expected a percentage in [0, 100)" in capsys.readouterr().err


def _checkpoint(parent: Path, name: str) -> list[Path]:
    return sorted(parent.glob(f".{name}.validate-*.resume"))


def test_a_killed_sweep_resumes_from_its_finished_samples(runs, home, tmp_path):
    """Killed (SIGTERM) once some samples are checkpointed; the rerun computes only the rest, same result."""
    scenario = _scenario_file(tmp_path)
    out = tmp_path / "resumed"
    cmd = belt_twin_argv("validate", "--scenario", str(scenario), "--out", str(out), "--workers", "2", "--quiet")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=checkout_env())
    seen, deadline = 0, time.monotonic() + 240
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            files = _checkpoint(tmp_path, "resumed")
            if files:
                seen = files[0].read_text().count('"key": "mc/')
                if seen >= 2:
                    break
            time.sleep(0.01)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert not out.exists()  # an interrupted run leaves no run folder
    assert _checkpoint(tmp_path, "resumed")  # but its finished results

    done = subprocess.run(cmd[:-1], capture_output=True, text=True, timeout=300,  # with progress lines
                          env=checkout_env())
    assert done.returncode == runs["local1"].exit_code, done.stderr
    computed, resumed = map(int, re.search(r"(\d+) results computed, (\d+) resumed", done.stdout).groups())
    assert computed + resumed == RESULTS
    assert resumed >= 3 * 4 + len(TASK_GROUPS) + seen  # consistency and budget done before the sweep
    assert computed == SAMPLES - (resumed - 3 * 4 - len(TASK_GROUPS)) and computed > 0
    counters = re.findall(r"^\[ *(\d+)/(\d+)\]", done.stderr, flags=re.M)
    assert counters and counters[-1][0] == counters[-1][1]  # the counter ends at [n/n] after a resume
    assert (out / VALIDATION_FILE).read_bytes() == (runs["local1"].path / VALIDATION_FILE).read_bytes()
    assert not _checkpoint(tmp_path, "resumed")  # a complete run removes its checkpoint
