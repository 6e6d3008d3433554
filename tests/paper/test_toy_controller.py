"""A controller registered in a test, its kind alone, appears in reproduce, in the comparison and in validate."""

from __future__ import annotations

import dataclasses
import functools
import json

from controllers.kinds import pid as pid_kind
from controllers.registry import registered
from controllers.spec import DesignSpec, LoopCertificateSpec, PIDSpec
from twin.cli import main
from twin.scenario import Scenario, save_scenario
from twin.scenario.comparison_settings import ComparisonSettings

# a PID with a slower derivative filter under its own name: nothing of the package knows it (picklable
# hooks: the process pools' workers register it too)
TOY = dataclasses.replace(pid_kind.KIND, name="toy", by_default=True, colour="#000000", description="a toy PID",
                          default_spec=functools.partial(PIDSpec, W_e=2.0, derivative_filter_ratio=5.0))
# short runs, the smallest grids, the LMI family, two front points: the files and the code paths are the real ones
TINY = dataclasses.replace(
    Scenario(name="tiny"), duration=0.6,
    design=dataclasses.replace(DesignSpec(), grid_points=1, loop=LoopCertificateSpec(grid_points=2)),
    comparison=ComparisonSettings(reproduce_designs="hand", synthesis="lmi", front_points=2, front_span=(0.5, 2.0),
                                  tuning_horizon=0.4, tolerance=0.02, twin_tolerance=0.025))


def test_a_registered_toy_controller_appears_in_reproduce_compare_and_validate(tmp_path, isolated):
    scenario = tmp_path / "tiny.toml"
    save_scenario(TINY, scenario)
    with registered(TOY):
        assert main(["reproduce", "--scenario", str(scenario), "--out", str(tmp_path / "rep"), "--quiet"]) in (0, 1)
        code = main(["validate", "--scenario", str(scenario), "--samples", "2", "--workers", "1",
                     "--out", str(tmp_path / "val"), "--quiet"])
    assert code in (0, 1)  # a check may fail on so short a run; the toy ran
    rep = tmp_path / "rep"
    assert "toy" in json.loads((rep / "controllers.json").read_text())  # reproduce's design set
    assert {f"toy__{p}__vertex1.csv" for p in ("twin", "reduced")} <= {f.name for f in (rep / "trajectories").iterdir()}
    doc = json.loads((rep / "comparison.json").read_text())  # the comparison compare runs and writes
    toy = doc["designs"]["toy"]
    assert abs(toy["twin_peak_torque_nm"] / doc["budget_nm"] - 1) <= TINY.comparison.acceptance
    assert len(doc["fronts"]["toy"]) == 3 and set(doc["over_baselines"]) == {"pid", "toy"}
    assert "| toy |" in (rep / "report.md").read_text()
    validation = json.loads((tmp_path / "val" / "validation.json").read_text())
    assert "toy" in validation["controllers"] and "toy" in validation["design_set"]["designs"]
