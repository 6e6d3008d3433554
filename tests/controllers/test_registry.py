"""The controller registry and the PID baseline's tuning rule (controllers alone, no twin)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controllers import pid
from controllers.augmentation import DesignModel
from controllers.design import design
from controllers.errors import DesignError, SpecError
from controllers.kinds import pid as pid_kind
from controllers.registry import (BUILTIN_KINDS, controller_kind, controller_names, default_names, paper_names,
                                  register, registered)
from controllers.runtime import FRICTION_NAMES, RIGID_NAMES
from controllers.spec import DesignSpec, PIDSpec

# a two-mass belt drive in the design model's coordinates (theta_d = g theta_l when the belt is rigid)
G, K_BELT, C_D, C_L = 4.0, 8.45, 0.004, 0.05


def rigid_model(J_d: float, J_l: float) -> DesignModel:
    """The four-state belt model written out from its equations (the oracle of the rule's inputs)."""
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-K_BELT / (G * G * J_d), K_BELT / (G * J_d), -C_D / J_d, 0],
                  [K_BELT / (G * J_l), -K_BELT / J_l, 0, -C_L / J_l]], dtype=float)
    return DesignModel(A=A, B1=np.array([[0], [0], [-K_BELT / (G * J_d)], [K_BELT / J_l]]),
                       B2=np.array([[0], [0], [1 / J_d], [0]]), C=np.array([[0, 1, 0, 0]]))


BOX = [rigid_model(d, l) for d in (0.0004, 0.00098) for l in (0.0065, 0.0085)]
PROBLEM = dict(sample_time=1e-3, torque_limit=0.5, reference=np.pi / 2, encoder_resolution=2 * np.pi / 16000)
TOY = dataclasses.replace(pid_kind.KIND, name="toy_pi", by_default=True, colour="#000000",
                          default_spec=lambda: PIDSpec(W_e=2.0, derivative_filter_ratio=5.0))


def test_the_built_in_controllers_are_registered_with_their_states():
    assert controller_names()[:len(BUILTIN_KINDS)] == BUILTIN_KINDS
    assert paper_names() == ("hinf", "hinf_backlash", "robust_lq") == default_names()  # the PID is opt-in
    assert controller_kind("hinf").plant_states == (*RIGID_NAMES, *FRICTION_NAMES)
    assert all(controller_kind(n).plant_states == RIGID_NAMES for n in ("hinf_backlash", "robust_lq", "pid"))
    assert len({controller_kind(n).colour for n in controller_names()}) == len(controller_names())


def test_a_name_is_registered_once_and_an_unknown_one_lists_the_registered():
    with pytest.raises(SpecError, match="kind.name = 'pid'"):
        register(dataclasses.replace(TOY, name="pid"))
    with pytest.raises(SpecError, match="controller = 'mpc': expected one of hinf, hinf_backlash, robust_lq, pid"):
        controller_kind("mpc")


def test_a_registered_controller_is_designed_by_name_and_gone_after():
    with registered(TOY):
        assert "toy_pi" in default_names() and DesignSpec().spec_of("toy_pi") == TOY.default_spec()
        toy = design("toy_pi", vertices=BOX, **PROBLEM)
        assert toy.certificate.ok and toy.velocity_filter_time_constant == pytest.approx(
            1 / (5.0 * pid.tune(PIDSpec(W_e=2.0), pid.rigid_body(BOX)).bandwidth), rel=1e-12)
    assert "toy_pi" not in controller_names()
    with pytest.raises(SpecError, match="design = 'toy_pi'"):
        design("toy_pi", vertices=BOX, **PROBLEM)


def test_the_design_spec_checks_each_kind_s_weights():
    with pytest.raises(SpecError, match=r"hinf_backlash.W_x.*4 weights"):
        DesignSpec(hinf_backlash=dataclasses.replace(DesignSpec().hinf_backlash, W_x=(0.1,) * 6))
    with pytest.raises(SpecError, match=r"pid.*a PIDSpec"):
        DesignSpec(pid=DesignSpec().robust_lq)


@pytest.mark.parametrize("W_e", [1.0, 12.6])
def test_the_pid_rule_places_a_triple_pole_on_the_rigid_body_model(W_e):
    body = pid.rigid_body(BOX)
    J_d, J_l = np.mean([0.0004, 0.00098]), np.mean([0.0065, 0.0085])
    assert (body.g, body.J, body.c) == pytest.approx((G, G * G * J_d + J_l, G * G * C_D + C_L), rel=1e-12)
    t = pid.tune(PIDSpec(W_e=W_e, W_u=2.0), body)
    # J theta'' = g u - c omega, u = K_i q - K_p theta - K_d g omega, q' = -theta: (s + w)^3
    A = np.array([[0, 1, 0], [-G * t.K_p / body.J, -(body.c + G * G * t.K_d) / body.J, G * t.K_i / body.J],
                  [-1, 0, 0]])
    assert np.poly(A) == pytest.approx(np.poly([-t.bandwidth] * 3), rel=1e-9)
    assert t.K_i == W_e / 2.0 and t.K == (0.0, -t.K_p, -t.K_d, 0.0, t.K_i)


def test_the_pid_is_certified_on_the_flexible_model_and_claims_no_bound():
    d = design("pid", vertices=BOX, grid=BOX[:1], **PROBLEM)
    assert d.certificate.ok and d.gamma is None and d.bound is None and d.solver is None
    assert d.certificate.bound is None and all(np.isfinite(p.hinf_norm) for p in d.certificate.vertices)
    assert max(p.max_real_part for p in d.certificate.vertices) < -0.5  # the pole region's decay
    entry = d.to_dict()
    assert entry["solver_status"] == "not run (a tuning rule)" and entry["K"] == [list(d.K)]
    # past the belt mode the rule's gains destabilize the flexible model: the certificate says so
    too_fast = DesignSpec(pid=PIDSpec(W_e=30.0))
    with pytest.raises(DesignError, match="vertex1: unstable"):
        design("pid", vertices=BOX, spec=too_fast, **PROBLEM)
