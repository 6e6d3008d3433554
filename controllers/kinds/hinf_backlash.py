"""``hinf_backlash``: polytopic H-infinity state feedback on the four-state model (backlash only)."""

from __future__ import annotations

from controllers.errors import SpecError
from controllers.kinds.lmi import lmi_family_spec, synthesize_lmi
from controllers.registry import ControllerKind
from controllers.states import RIGID_NAMES
from controllers.spec import HinfSpec


def check_spec(spec: HinfSpec) -> None:
    """No friction states: the law options about them keep their defaults."""
    for field_name, default in (("bristle_feedback", True), ("friction_free_vertices", False)):
        if getattr(spec, field_name) is not default:
            raise SpecError(f"hinf_backlash.{field_name}", getattr(spec, field_name),
                            f"{str(default).lower()} (hinf_backlash has no friction states)")


KIND = ControllerKind(
    name="hinf_backlash", spec_type=HinfSpec, plant_states=RIGID_NAMES, synthesize=synthesize_lmi,
    family_spec=lmi_family_spec, colour="#2ca02c", paper=True, check_spec=check_spec,
    description="polytopic H-infinity state feedback on the four-state model (backlash only)")
