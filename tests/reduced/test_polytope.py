"""The 4-vertex inertia polytope (eq. 29-31): exact because the matrices are affine in 1/J."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from twin.errors import ParameterError
from twin.reduced.model import design_model
from twin.reduced.polytope import polytope_weights, vertex_models
from twin.scenario.parameters import InertiaBox, PlantParams

PLANT = PlantParams()
BOX = InertiaBox()
MATRICES = ("A", "B1", "B2", "C")
unit = st.floats(0.0, 1.0)


def _point(box: InertiaBox, s: float, t: float) -> tuple[float, float]:
    (dmin, dmax), (lmin, lmax) = box.J_d_star, box.J_l
    return dmin + s * (dmax - dmin), lmin + t * (lmax - lmin)


def _combination(models, weights, key):
    return sum(w * getattr(m, key) for w, m in zip(weights, models))


def test_vertices_are_the_corners_in_the_order_of_eq_31():
    (dmin, dmax), (lmin, lmax) = (4.0e-4, 9.8e-4), (6.5e-3, 8.5e-3)  # paper eq. 29-30
    assert BOX.J_d_star == (dmin, dmax) and BOX.J_l == (lmin, lmax)
    corners = [(v.name, v.J_d_star, v.J_l) for v in BOX.vertices()]
    assert corners == [("vertex1", dmin, lmin), ("vertex2", dmax, lmin),
                       ("vertex3", dmin, lmax), ("vertex4", dmax, lmax)]
    models = vertex_models(PLANT, BOX)
    assert [(m.J_d_star, m.J_l) for m in models] == [c[1:] for c in corners]
    assert BOX.paper_case().J_d_star == dmin and BOX.paper_case().J_l == lmin


@pytest.mark.parametrize("friction_states", (True, False))
@given(s=unit, t=unit)
def test_models_in_the_box_are_convex_combinations_of_the_vertices(friction_states, s, t):
    J_d, J_l = _point(BOX, s, t)
    weights = polytope_weights(BOX, J_d, J_l)
    assert np.all(weights >= 0.0) and weights.sum() == pytest.approx(1.0, abs=1e-15)
    models = vertex_models(PLANT, BOX, friction_states=friction_states)
    m = design_model(PLANT, J_d, J_l, friction_states=friction_states)
    for key in MATRICES:
        exact = getattr(m, key)
        np.testing.assert_allclose(_combination(models, weights, key), exact,
                                   rtol=1e-12, atol=1e-13 * np.max(np.abs(exact)))


def test_weights_are_the_unit_vectors_at_the_vertices():
    for i, v in enumerate(BOX.vertices()):
        np.testing.assert_allclose(polytope_weights(BOX, v.J_d_star, v.J_l), np.eye(4)[i], atol=1e-15)


def test_weights_linear_in_J_would_not_be_exact():
    """Interpolating in ``J`` instead of ``1/J`` misses by about 20 % at the box centre."""
    J_d, J_l = _point(BOX, 0.5, 0.5)
    m, models = design_model(PLANT, J_d, J_l), vertex_models(PLANT, BOX)
    wrong = _combination(models, [0.25] * 4, "B2")
    assert abs(wrong[2, 0] / m.B2[2, 0] - 1.0) > 0.1
    right = _combination(models, polytope_weights(BOX, J_d, J_l), "B2")
    assert right[2, 0] == pytest.approx(m.B2[2, 0], rel=1e-13)


def test_a_degenerate_box_is_still_exact():
    box = InertiaBox(J_d_star=(5e-4, 5e-4), J_l=(6.5e-3, 8.5e-3))
    w = polytope_weights(box, 5e-4, 7e-3)
    models = vertex_models(PLANT, box)
    m = design_model(PLANT, 5e-4, 7e-3)
    np.testing.assert_allclose(_combination(models, w, "A"), m.A, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("J_d, J_l", ((3.9e-4, 7e-3), (5e-4, 8.6e-3), (1e-2, 1e-2)))
def test_outside_the_box_is_refused(J_d, J_l):
    with pytest.raises(ParameterError) as info:
        polytope_weights(BOX, J_d, J_l)
    assert info.value.name == "inertias" and info.value.value == (J_d, J_l)
    assert "box" in info.value.expected
