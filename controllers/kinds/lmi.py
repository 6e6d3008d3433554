"""What the paper's three LMI designs share: their synthesis loop and their effort family.

Not a controller itself (it registers nothing): ``hinf``, ``hinf_backlash`` and
``robust_lq`` call it.
"""

from __future__ import annotations

import dataclasses


def synthesize_lmi(kind, spec, design_spec, **problem):
    """Synthesize and certify ``kind`` by the LMI loop of :func:`controllers.design.lmi_design`."""
    from controllers.design import lmi_design

    return lmi_design(name=kind.name, spec=spec, design_spec=design_spec, friction=kind.friction_states,
                      **problem)


def lmi_family_spec(own, *, W_e: float, W_x, W_x_friction, W_u: float, refine: bool, **_):
    """The member ``W_e``: the common ``W_x`` and ``W_u``, the paper's one Lyapunov matrix, ``refine`` as asked."""
    return dataclasses.replace(own, W_x=tuple(W_x), W_e=float(W_e), W_u=W_u, lyapunov="common", refine=refine)
