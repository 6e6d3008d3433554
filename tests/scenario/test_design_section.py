"""The scenario's ``[design]`` section: the weights round-trip through the TOML, bad ones are ParameterErrors."""

from __future__ import annotations

import dataclasses

import pytest

from controllers.spec import DesignSpec, HinfSpec, PoleRegion
from twin.errors import ParameterError
from twin.scenario import Scenario, load_scenario, save_scenario, scenario_from_dict, scenario_to_dict


def test_the_weights_round_trip_through_the_scenario_toml(tmp_path):
    spec = dataclasses.replace(
        DesignSpec(), hinf_backlash=HinfSpec(W_e=2.5, region=PoleRegion.none()), grid_points=2)
    scenario = dataclasses.replace(Scenario(), design=spec)
    path = tmp_path / "s.toml"
    save_scenario(scenario, path)
    assert load_scenario(path) == scenario
    assert "max_pole_magnitude_per_sample = inf" in path.read_text()


def test_a_partial_design_table_keeps_the_other_defaults():
    data = {"design": {"hinf": {"W_u": 2.0}}}
    s = scenario_from_dict(data)
    assert s.design.hinf.W_u == 2.0 and s.design.hinf.W_x == DesignSpec().hinf.W_x


@pytest.mark.parametrize("path, value, name", [
    (("design", "hinf", "W_u"), -1.0, "design.hinf.W_u"),
    (("design", "robust_lq", "region", "min_damping"), 2.0, "design.robust_lq.region.min_damping"),
    (("design", "hinf_backlash", "W_x"), [1.0, 1.0], "design.hinf_backlash.W_x"),
    (("design", "hinf", "bristle_feedback"), "no", "design.hinf.bristle_feedback"),
    (("design", "hinf_backlash", "friction_free_vertices"), True, "design.hinf_backlash.friction_free_vertices"),
    (("comparison", "bristle_feedback"), 0, "comparison.bristle_feedback"),
])
def test_bad_weights_in_a_scenario_file_are_parameter_errors(path, value, name):
    data = scenario_to_dict(Scenario())
    table = data
    for key in path[:-1]:
        table = table[key]
    table[path[-1]] = value
    with pytest.raises(ParameterError) as err:
        scenario_from_dict(data)
    assert err.value.name == name
