"""``hinf``: the paper's proposed design, polytopic H-infinity state feedback with the friction states.

Six plant states ``[theta_d, theta_l, omega_d, omega_l, z_d, z_l]``, ``w = [d_alpha, r]``
(:mod:`controllers.hinf`); in the effort family its law is the comparison's
(``bristle_feedback``, ``friction_free_vertices``) and ``W_x_friction`` weights
its bristle states.
"""

from __future__ import annotations

import dataclasses

from controllers.kinds.lmi import lmi_family_spec, synthesize_lmi
from controllers.registry import ControllerKind
from controllers.states import FRICTION_NAMES, RIGID_NAMES
from controllers.spec import HinfSpec


def family_spec(own: HinfSpec, *, W_x, W_x_friction, bristle_feedback: bool, friction_free_vertices: bool,
                **common) -> HinfSpec:
    """The member ``W_e`` of ``hinf``'s family (its bristle states weighted by ``W_x_friction``)."""
    member = lmi_family_spec(own, W_x=(*W_x, *W_x_friction), W_x_friction=W_x_friction, **common)
    return dataclasses.replace(member, bristle_feedback=bristle_feedback,
                               friction_free_vertices=friction_free_vertices)


KIND = ControllerKind(
    name="hinf", spec_type=HinfSpec, plant_states=(*RIGID_NAMES, *FRICTION_NAMES), synthesize=synthesize_lmi,
    family_spec=family_spec, colour="#1f77b4", paper=True,
    description="polytopic H-infinity state feedback on the model with the friction states (the paper's)")
