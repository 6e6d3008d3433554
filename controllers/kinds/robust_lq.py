"""``robust_lq``: guaranteed-cost LQ over the polytope on the four-state model (backlash and friction ignored)."""

from __future__ import annotations

from controllers.kinds.lmi import lmi_family_spec, synthesize_lmi
from controllers.registry import ControllerKind
from controllers.states import RIGID_NAMES
from controllers.spec import LQSpec

KIND = ControllerKind(
    name="robust_lq", spec_type=LQSpec, plant_states=RIGID_NAMES, synthesize=synthesize_lmi,
    family_spec=lmi_family_spec, colour="#d62728", paper=True,
    description="guaranteed-cost LQ over the polytope on the four-state model")
