"""``pid``: the baseline a practitioner would pick, PI on the load angle with drive-velocity damping.

Its rule and synthesis are :mod:`controllers.pid` (imported when it is designed: the
registry loads without the synthesis stack); its effort family is its ``W_e``, the
integral gain.
"""

from __future__ import annotations

from controllers.registry import ControllerKind
from controllers.states import RIGID_NAMES
from controllers.spec import PIDSpec


def synthesize(kind, spec, design_spec, **problem):
    """Tune by the triple-pole rule and certify (:func:`controllers.pid.synthesize`)."""
    from controllers import pid

    return pid.synthesize(kind, spec, design_spec, **problem)


def family_spec(own: PIDSpec, *, W_e: float, W_u: float, **_) -> PIDSpec:
    """The member ``W_e`` (the integral gain ``W_e / W_u``; the rule's constants its own)."""
    return PIDSpec(W_e=float(W_e), W_u=W_u, derivative_filter_ratio=own.derivative_filter_ratio, W_x=own.W_x,
                   region=own.region, objective_loop=own.objective_loop)


KIND = ControllerKind(
    name="pid", spec_type=PIDSpec, plant_states=RIGID_NAMES, synthesize=synthesize, family_spec=family_spec,
    colour="#ff7f0e", by_default=False,
    description="PI on the load angle with drive-velocity damping, tuned by a triple-pole rule")
