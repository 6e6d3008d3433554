"""controllers.design.design alone: the torque check, the input bound, an infeasible region, bad input."""

from __future__ import annotations

import dataclasses
import math

import pytest

from controllers.design import design
from controllers.errors import DesignError, SpecError
from controllers.spec import DesignSpec, HinfSpec, LQSpec, PoleRegion
from support.paper_problem import vertices


def _models(friction: bool):
    """The paper's vertices (tests/support/paper_problem.npz), with the bristle states if ``friction``."""
    return vertices("hinf" if friction else "robust_lq")


COMMON = dict(sample_time=1e-3, torque_limit=0.5, reference=math.pi / 2, encoder_resolution=2 * math.pi / 16000)


def test_too_aggressive_weights_fail_the_torque_check_with_a_clear_error():
    spec = DesignSpec(robust_lq=LQSpec(W_e=100.0), torque_margin=0.0)  # no input bound
    with pytest.raises(DesignError, match=r"design 'robust_lq': the certificate failed: vertex1: "
                                          r"unsaturated step of 1\.571 rad needs .* N m > torque limit 0\.5"):
        design("robust_lq", vertices=_models(False), spec=spec, **COMMON)


def test_the_input_bound_raises_w_u_until_the_step_fits():
    spec = DesignSpec(robust_lq=LQSpec(W_e=100.0))
    d = design("robust_lq", vertices=_models(False), spec=spec, **COMMON)
    assert d.W_u_requested == 1.0 and d.spec.W_u > 1.0
    assert d.output.D2[-1, 0] == d.spec.W_u
    assert max(p.step.peak_torque for p in d.certificate.vertices) <= spec.torque_margin * 0.5
    default = design("robust_lq", vertices=_models(False), **COMMON)
    assert default.spec.W_u == default.W_u_requested  # the defaults fit without it


def test_an_infeasible_region_is_a_clear_error():
    region = PoleRegion(min_decay_rate=200.0, max_pole_magnitude_per_sample=0.1)  # -200 >= Re s, |s| <= 100
    spec = dataclasses.replace(DesignSpec(), hinf_backlash=HinfSpec(region=region))
    with pytest.raises(DesignError, match=r"design 'hinf_backlash': .*(infeasible|optimal|numerically)"):
        design("hinf_backlash", vertices=_models(False), spec=spec, **COMMON)


def test_bad_input_names_the_parameter():
    with pytest.raises(SpecError, match="vertices"):
        design("hinf", vertices=_models(False), bristle_poles=(101.2, 165.48), **COMMON)
    with pytest.raises(SpecError, match="bristle_poles"):
        design("hinf", vertices=_models(True), bristle_poles=(1.0, 2.0), **COMMON)
    with pytest.raises(SpecError, match="design"):
        design("mpc", vertices=_models(False), **COMMON)
    with pytest.raises(SpecError, match="torque_limit"):
        design("robust_lq", vertices=_models(False), **{**COMMON, "torque_limit": -1.0})
