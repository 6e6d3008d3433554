"""The design pass (``twin.design``): designing runs without the twin, and its specification is an argument.

The subprocess test starts a fresh interpreter on this checkout, designs the
paper scenario's hand designs with both certificates and the loop's margins
(:func:`twin.design.designs.design_all`, about 10 s: the whole pass, in a
process of its own so that nothing another test imported is counted) and
reads ``sys.modules``: neither MuJoCo nor dm_control nor ``twin.plant`` may be
there. The same process then imports the closed loop and sees MuJoCo appear:
the probe sees the module when it is there.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np

from support.checkout import checkout_env
from twin.design.designs import design_one
from twin.design.problem import design_problem
from twin.scenario import Scenario

TWIN_MODULES = ("mujoco", "dm_control", "twin.plant")

PROBE = f"""
import json, sys
from twin.design.designs import design_all
from twin.scenario import Scenario

designs = design_all(Scenario())
def loaded():
    return sorted(m for m in sys.modules if m.split(".")[0] in {TWIN_MODULES!r} or m.startswith("twin.plant"))
report = {{"designs": {{n: {{"loop_ok": d.loop_certificate.ok, "model_ok": d.certificate.ok,
                             "margins": len(d.loop_certificate.margins or ())}} for n, d in designs.items()}},
          "after_design": loaded()}}
import twin.engine.scalar  # noqa: F401 (the probe bites: the closed loop brings MuJoCo)
report["after_closed_loop"] = loaded()
print(json.dumps(report))
"""


def test_designing_imports_no_mujoco():
    out = subprocess.run([sys.executable, "-c", PROBE], env=checkout_env(), capture_output=True, text=True,
                         timeout=300, check=True)
    report = json.loads(out.stdout.splitlines()[-1])
    assert set(report["designs"]) == {"hinf", "hinf_backlash", "robust_lq"}
    for name, d in report["designs"].items():
        assert d["model_ok"] is True and d["margins"] > 0, name  # both certificates ran, the margins too
    assert report["designs"]["hinf_backlash"]["loop_ok"] is True
    assert report["after_design"] == []
    assert "mujoco" in report["after_closed_loop"] and "twin.plant.builder" in report["after_closed_loop"]


SCENARIO = Scenario()


def _spec(W_e: float, loop_points: int):
    """The hand ``[design]`` with ``hinf_backlash``'s tracking weight ``W_e`` and a coarser loop grid."""
    s = SCENARIO.design
    return dataclasses.replace(s, hinf_backlash=dataclasses.replace(s.hinf_backlash, W_e=W_e),
                               loop=dataclasses.replace(s.loop, grid_points=loop_points))


def test_the_specification_passes_down_as_an_argument():
    spec = _spec(2.0, 3)
    by_argument = design_one(SCENARIO, "hinf_backlash", spec=spec)
    by_scenario = design_one(dataclasses.replace(SCENARIO, design=spec), "hinf_backlash")
    assert by_argument.spec.W_e == 2.0 and SCENARIO.design.hinf_backlash.W_e != 2.0  # the scenario is as it was
    np.testing.assert_array_equal(by_argument.K, by_scenario.K)  # bit for bit
    assert by_argument.bound == by_scenario.bound
    # the loop certificate ran on the argument's 3 x 3 grid, not the scenario's
    assert by_argument.loop_certificate.points == 9 == by_scenario.loop_certificate.points
    assert [c.spectral_radius for c in by_argument.loop_certificate.checks] == \
        [c.spectral_radius for c in by_scenario.loop_certificate.checks]
    hand = design_one(SCENARIO, "hinf_backlash", loop=False)
    assert not np.array_equal(hand.K, by_argument.K)  # another W_e: other gains (the comparison bites)


def test_the_problem_is_assembled_once_for_both_certificates():
    spec = _spec(2.0, 4)
    p = design_problem(SCENARIO, "hinf", spec)
    assert len(p.vertices) == 4 and len(p.friction_free) == 4 and p.bristle_poles is not None
    assert len(p.grid) == spec.grid_points ** 2 and len(p.dense_grid) == 16
    assert [len(v) for v in p.loop.plants.values()] == [16] and len(p.loop.friction_free) == 16
    assert all(m.A.shape == (6, 6) for m in p.vertices) and all(m.A.shape == (4, 4) for m in p.friction_free)
    assert p.loop.min_decay_rate == spec.loop.min_decay_rate
    rigid = design_problem(SCENARIO, "robust_lq", spec)
    assert rigid.friction_free is None and rigid.bristle_poles is None and rigid.vertices[0].A.shape == (4, 4)
