"""The 4-vertex inertia polytope (paper eq. 29-31).

The design-model matrices are affine in ``(1/J_d*, 1/J_l)``, not in the
inertias, so the model at any ``(J_d*, J_l)`` in the box is *exactly* the convex
combination of the vertex models with the bilinear weights of
:func:`polytope_weights`, computed in ``1/J``.
"""

from __future__ import annotations

import numpy as np

from twin.errors import ParameterError
from twin.reduced.model import LinearModel, design_model
from twin.scenario.parameters import InertiaBox, PlantParams


def vertex_models(plant: PlantParams, box: InertiaBox, *,
                  friction_states: bool = True) -> tuple[LinearModel, ...]:
    """Design models at ``vertex1`` .. ``vertex4`` (order of eq. 31)."""
    return tuple(design_model(plant, v.J_d_star, v.J_l, friction_states=friction_states)
                 for v in box.vertices())


def polytope_weights(box: InertiaBox, J_d_star: float, J_l: float) -> np.ndarray:
    """Weights ``lambda_i >= 0``, ``sum = 1``, with ``M(J) = sum lambda_i M(vertex_i)``.

    Raises
    ------
    ParameterError
        If ``(J_d_star, J_l)`` is outside the box.
    """
    if not box.contains(J_d_star, J_l):
        raise ParameterError("inertias", (J_d_star, J_l), f"a point of the box {box}")
    (dmin, dmax), (lmin, lmax) = box.J_d_star, box.J_l
    s = 1.0 if dmin == dmax else (1 / J_d_star - 1 / dmax) / (1 / dmin - 1 / dmax)
    t = 1.0 if lmin == lmax else (1 / J_l - 1 / lmax) / (1 / lmin - 1 / lmax)
    return np.array([s * t, (1 - s) * t, s * (1 - t), (1 - s) * (1 - t)])
