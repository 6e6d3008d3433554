"""Design specifications: bad weights refused with the field named (the scenario's ``[design]``: tests/scenario)."""

from __future__ import annotations

import math

import pytest

from controllers.augmentation import performance_output
from controllers.errors import SpecError
from controllers.spec import DesignSpec, HinfSpec, LQSpec, PoleRegion


@pytest.mark.parametrize("kwargs, field", [
    ({"W_u": 0.0}, "W_u"), ({"W_u": -1.0}, "W_u"), ({"W_e": math.nan}, "W_e"), ({"W_e": True}, "W_e"),
    ({"W_x": (0.1, -0.1, 0.01, 0.01)}, "W_x"), ({"W_x": ()}, "W_x"), ({"W_x": (0.1, math.inf, 1, 1)}, "W_x"),
    ({"bristle_feedback": "no"}, "bristle_feedback"), ({"friction_free_vertices": 1}, "friction_free_vertices"),
])
def test_bad_weights_are_refused(kwargs, field):
    with pytest.raises(SpecError, match=rf"^{field} = .*expected"):
        HinfSpec(**kwargs)


@pytest.mark.parametrize("kwargs, field", [
    ({"min_decay_rate": -1.0}, "min_decay_rate"), ({"max_pole_magnitude_per_sample": 0.0},
                                                    "max_pole_magnitude_per_sample"),
    ({"min_damping": 1.0}, "min_damping"), ({"max_pole_magnitude_per_sample": math.nan},
                                             "max_pole_magnitude_per_sample"),
])
def test_bad_regions_are_refused(kwargs, field):
    with pytest.raises(SpecError, match=rf"^{field} = "):
        PoleRegion(**kwargs)


def test_design_spec_checks_sizes_and_margins():
    with pytest.raises(SpecError, match=r"^hinf\.W_x = .*6 weights"):
        DesignSpec(hinf=HinfSpec())
    with pytest.raises(SpecError, match=r"^initial_covariance = .*5 variances"):
        LQSpec(initial_covariance=(1.0, 1.0))
    with pytest.raises(SpecError, match="^lmi_margin"):
        DesignSpec(lmi_margin=0.5)
    with pytest.raises(SpecError, match="^grid_points"):
        DesignSpec(grid_points=0)
    with pytest.raises(SpecError, match="W_u"):
        performance_output(W_x=(1.0,), W_e=1.0, W_u=0.0)
    with pytest.raises(SpecError, match=r"^hinf_backlash\.bristle_feedback = False.*no friction states"):
        DesignSpec(hinf_backlash=HinfSpec(bristle_feedback=False))


def test_performance_output_is_eq_33():
    out = performance_output(W_x=(1.0, 2.0), W_e=3.0, W_u=4.0)
    assert out.C2.tolist() == [[1, 0, 0], [0, 2, 0], [0, 0, 3], [0, 0, 0]]
    assert out.D2.tolist() == [[0], [0], [0], [4]]
    assert (out.C2.T @ out.D2 == 0).all()


def test_controllers_never_import_twin():
    import subprocess
    import sys

    code = ("import sys, controllers.design, controllers.certificate, controllers.runtime; "
            "print(sorted(m for m in sys.modules if m == 'twin' or m.startswith('twin.')))")
    from support.checkout import checkout_env

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=checkout_env())
    assert out.returncode == 0 and out.stdout.strip() == "[]"
