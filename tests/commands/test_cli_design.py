"""``belt-twin design --out DIR``: the files and their keys, the certified word; bad input exits 2 and writes nothing."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np

from controllers.spec import DesignSpec, LQSpec
from support.checkout import belt_twin_argv, checkout_env
from twin.cli import main
from twin.scenario import Scenario, load_scenario, save_scenario
from twin.scenario.comparison_settings import ComparisonSettings

HAND = ComparisonSettings(reproduce_designs="hand")


def printed_words(out: str) -> dict[str, str]:
    """``{design: "certified" | "NOT CERTIFIED"}`` from the word line ``design`` prints per design."""
    words = {}
    for line in out.splitlines():
        for name in ("hinf", "hinf_backlash", "robust_lq"):
            if line.startswith(f"  {name}: "):
                words[name] = line.split(": ", 1)[1].split(" (")[0]
    return words


def conjunction(entry: dict) -> bool:
    """Every certificate of a controllers.json entry holds (the loop's includes the friction-removed checks)."""
    loop = entry["loop_certificate"]
    return (entry["certificate"]["ok"] and loop["ok"]
            and all(c["spectral_radius"] <= loop["radius_bound"] for c in loop["checks"]))


def test_design_writes_controllers_and_scenario(tmp_path, capsys):
    """The matched design set (the default), of the LMI family: the files and words are the refined family's
    too (whose matching costs 20 s here; it is tests/paper/test_comparison.py's and docs/comparison.md's)."""
    scenario = dataclasses.replace(Scenario(name="lmi"), comparison=ComparisonSettings(synthesis="lmi"))
    save_scenario(scenario, tmp_path / "lmi.toml")
    out = tmp_path / "run" / "nested"
    assert main(["design", "--scenario", str(tmp_path / "lmi.toml"), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".belt-twin-run", "controllers.json", "scenario.toml"]
    assert load_scenario(out / "scenario.toml") == scenario
    data = json.loads((out / "controllers.json").read_text())
    assert list(data) == ["hinf", "hinf_backlash", "robust_lq"]
    for name, entry in data.items():
        assert {"state_names", "K", "sample_time", "solver_status", "certificate", "vertices"} <= set(entry)
        assert entry["solver_status"] == "optimal" and entry["certificate"]["ok"]
        assert entry["sample_time"] == Scenario().control_period
        assert entry["objective"] == ("cost_bound" if name == "robust_lq" else "gamma")
        assert entry[entry["objective"]] > 0
        assert len(entry["K"]) == 1 and len(entry["K"][0]) == len(entry["state_names"])
        for v in entry["vertices"]:
            assert set(v) >= {"A", "B1", "B2", "C2", "D2"}
            assert np.array(v["A"]).shape == (len(entry["K"][0]),) * 2
    out = capsys.readouterr().out
    assert out.startswith("design set: matched")  # the default: the effort-matched designs
    words = printed_words(out)
    for name, entry in data.items():
        assert words[name] == ("certified" if conjunction(entry) else "NOT CERTIFIED") and entry["certified"]
        assert f"{name}: W_e = {entry['spec']['W_e']:.4g}," in out  # the W_e that was designed


def test_the_hand_hinf_prints_not_certified_naming_the_friction_removed_check(tmp_path, capsys):
    path = tmp_path / "hand.toml"
    save_scenario(dataclasses.replace(Scenario(name="hand"), comparison=HAND), path)
    assert main(["design", "--scenario", str(path), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "out" / "controllers.json").read_text())
    assert out.startswith("design set: hand")
    words = printed_words(out)
    assert words == {name: "certified" if conjunction(e) else "NOT CERTIFIED" for name, e in data.items()}
    assert {n: e["certified"] for n, e in data.items()} == {n: w == "certified" for n, w in words.items()}
    hinf = data["hinf"]
    # the design model's certificate holds; the loop that runs is stable only with the friction it cancels
    assert hinf["certificate"]["ok"] and hinf["loop_certificate"]["relies_on_friction"]
    assert words["hinf"] == "NOT CERTIFIED" and words["hinf_backlash"] == "certified"
    assert "FAILS    loop certificate with the friction removed: sampled spectral radius" in out
    assert "hinf: NOT CERTIFIED (loop certificate with the friction removed: FAILS)" in out


def test_the_scenario_file_drives_the_design(tmp_path):
    scenario = dataclasses.replace(Scenario(name="soft"), comparison=HAND,
                                   design=dataclasses.replace(DesignSpec(), robust_lq=LQSpec(W_e=2.0)))
    path = tmp_path / "soft.toml"
    save_scenario(scenario, path)
    assert main(["design", "--scenario", str(path), "--out", str(tmp_path / "out")]) == 0
    assert load_scenario(tmp_path / "out" / "scenario.toml") == scenario
    entry = json.loads((tmp_path / "out" / "controllers.json").read_text())["robust_lq"]
    assert entry["spec"]["W_e"] == 2.0


def test_an_uncertifiable_specification_exits_2_and_writes_nothing(tmp_path, capsys):
    scenario = dataclasses.replace(Scenario(), comparison=HAND,
                                   design=DesignSpec(robust_lq=LQSpec(W_e=100.0), torque_margin=0.0))
    path = tmp_path / "hot.toml"
    save_scenario(scenario, path)
    out = tmp_path / "out"
    assert main(["design", "--scenario", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "design.robust_lq" in err and "torque limit" in err and "Traceback" not in err
    assert not out.exists()


def test_out_that_is_a_file_exits_2(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["design", "--out", str(target)]) == 2
    assert "out" in capsys.readouterr().err and target.read_text() == "x"


def test_bad_weights_exit_2_from_a_fresh_process(tmp_path):
    """``python -m twin`` of this checkout, started outside it (tests/support/checkout.py)."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[design.hinf]\nW_u = -1.0\n")
    proc = subprocess.run(belt_twin_argv("design", "--scenario", str(bad), "--out", str(tmp_path / "out")),
                          cwd=tmp_path, env=checkout_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "design.hinf.W_u = -1.0: expected a finite number > 0" in proc.stderr
    assert not (tmp_path / "out").exists()
