"""``belt-twin model``: the printed design model, its JSON form, and bad input -> exit 2."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from support.checkout import belt_twin_argv, checkout_env
from twin.cli import main
from twin.reduced.model import STATE_NAMES, belt_mode, design_model
from twin.scenario import Scenario, save_scenario
from twin.scenario.parameters import InertiaBox, PlantParams


def _run_script(args, cwd):
    """``python -m twin`` of this checkout in a fresh process started in ``cwd`` (tests/support/checkout.py)."""
    return subprocess.run(belt_twin_argv(*args), cwd=cwd, env=checkout_env(), capture_output=True,
                          text=True, timeout=120)


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_json_matrices_are_the_design_model(capsys):
    report = _json(capsys, ["model", "--json"])
    assert report["state_names"] == list(STATE_NAMES)
    plant, box = PlantParams(), InertiaBox()
    assert len(report["vertices"]) == 4
    for vertex, case in zip(report["vertices"], box.vertices()):
        assert {"J_d", "J_l", "A", "B1", "B2", "C"} <= set(vertex)
        assert (vertex["J_d"], vertex["J_l"]) == (case.J_d_star, case.J_l)
        m = design_model(plant, case.J_d_star, case.J_l)
        for key in ("A", "B1", "B2", "C"):
            np.testing.assert_array_equal(np.array(vertex[key]), getattr(m, key))  # JSON floats are exact
        poles = np.array([complex(re, im) for re, im in vertex["poles"]])
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(m.A)),
                                   rtol=1e-9, atol=1e-9)
        wn, zeta = belt_mode(plant, case.J_d_star, case.J_l)
        assert vertex["belt_mode_rad_s"] == wn and vertex["belt_mode_damping"] == zeta


def test_json_follows_the_scenario_file(tmp_path, capsys):
    scenario = Scenario(plant=PlantParams(K_L=20.0), box=InertiaBox(J_d_star=(5e-4, 6e-4)))
    path = tmp_path / "stiff.toml"
    save_scenario(scenario, path)
    report = _json(capsys, ["model", "--scenario", str(path), "--json"])
    first = report["vertices"][0]
    assert first["J_d"] == 5e-4
    m = design_model(scenario.plant, 5e-4, 6.5e-3)
    np.testing.assert_array_equal(np.array(first["A"]), m.A)
    assert first["belt_mode_rad_s"] == pytest.approx(math.sqrt(20.0 * (1 / 6.5e-3 + 1 / (16 * 5e-4))))


def test_text_output_names_states_inertias_matrices_poles_and_belt_mode(capsys):
    assert main(["model"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("state x = [theta_d, theta_l, omega_d, omega_l, z_d, z_l]")
    for case in InertiaBox().vertices():
        assert f"{case.name}: J_d* = {case.J_d_star:.4g} kg m^2, J_l = {case.J_l:.4g} kg m^2" in out
    for key in ("A =", "B1 =", "B2 =", "C =", "poles:", "belt mode:"):
        assert out.count(key) == 4
    assert "51.19 rad/s" in out  # vertex1, the paper's condition


BAD_SCENARIOS = {
    "inverted_range.toml": ("[box]\nJ_l = [8.5e-3, 6.5e-3]\n", "box.J_l", "low <= high"),
    "unknown_key.toml": ("[plant]\nK_l = 8.45\n", "plant.K_l", "one of the keys"),
    "sample_period.toml": ("control_period = 2.5e-4\n", "control_period", "multiple of physics_timestep"),
    "nonfinite.toml": ("[plant.lugre_load]\nsigma1 = nan\n", "plant.lugre_load.sigma1", "finite"),
    "negative_backlash.toml": ("[plant]\nbacklash = -0.021\n", "plant.backlash", ">= 0"),
    "gear.toml": ("[plant.transmission]\nteeth_idler_top = -36\n", "plant.transmission.teeth_idler_top",
                  "teeth > 0"),
    "malformed.toml": ("[plant\n", "--scenario", "valid TOML"),
}


@pytest.mark.parametrize("filename", BAD_SCENARIOS)
def test_bad_scenario_exits_2_in_process(tmp_path, capsys, filename):
    text, name, expected = BAD_SCENARIOS[filename]
    path = tmp_path / filename
    path.write_text(text)
    assert main(["model", "--scenario", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"belt-twin model: error: {name} = ")
    assert expected in captured.err
    assert captured.err.count("\n") == 1


def test_bad_scenarios_exit_2_from_a_fresh_process(tmp_path):
    """The process's own exit path, for one value refused, one file that is no TOML and one that is missing
    (every message is checked in process above; a fresh process costs ~2 s of imports)."""
    for filename in ("nonfinite.toml", "malformed.toml"):
        text, name, expected = BAD_SCENARIOS[filename]
        path = tmp_path / filename
        path.write_text(text)
        result = _run_script(["model", "--scenario", str(path)], cwd=tmp_path)
        assert result.returncode == 2, result.stderr
        assert result.stdout == ""
        assert "Traceback" not in result.stderr
        assert result.stderr.startswith(f"belt-twin model: error: {name} = ")
        assert expected in result.stderr
    for missing, expected in ((tmp_path / "nope.toml", "existing TOML file"),):
        result = _run_script(["model", "--scenario", str(missing)], cwd=tmp_path)
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert expected in result.stderr


def test_a_fresh_process_prints_the_same_json(tmp_path, capsys):
    result = _run_script(["model", "--json"], cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == _json(capsys, ["model", "--json"])
    assert list(tmp_path.iterdir()) == []  # prints, writes nothing


def test_unknown_option_is_a_usage_error():
    with pytest.raises(SystemExit) as info:
        main(["model", "--no-such-option"])
    assert info.value.code == 2


def test_the_fresh_process_runs_this_checkout(tmp_path):
    """The subprocess tests start ``python -m twin`` of the tree under test, from outside it."""
    from support.checkout import CHECKOUT

    code = "import twin, controllers; print(twin.__file__); print(controllers.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=checkout_env(), capture_output=True,
                         text=True, timeout=60, check=True)
    for line in out.stdout.split():
        assert Path(line).resolve().is_relative_to(CHECKOUT), line
