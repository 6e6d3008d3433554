"""The backlash stop as a contact: its restitution and the MuJoCo damping ratio that gives it.

MuJoCo's soft limit with ``solref = (tc, zeta)`` and a constant impedance
``d`` moves the penetration ``p >= 0`` of a free impact (nothing else acting
on the two sides of the backlash) as ``p'' = -(2/tc) p' - p/(tc zeta)^2``
(MuJoCo's "Computation: soft constraints": ``b = 2/(d tc)``,
``k = d/(d^2 tc^2 zeta^2)``, the constrained acceleration ``-d (b p' + k p)``),
from ``p(0) = 0``, ``p'(0) = v``. The limit pushes only (its force is
clamped at zero), and its force is proportional to that acceleration, so the
contact ends at the first ``t* > 0`` where ``2 p'/tc + p/(tc zeta)^2 = 0``;
from there the sides coast apart at ``-p'(t*)``. The coefficient of
restitution ``e = -p'(t*) / v`` depends on ``zeta`` alone (not on ``tc``, ``d``
or the speed): ``e^-2 = 0.135`` for the critically damped stop, towards 1 as
``zeta -> 0``, towards 0 as ``zeta`` grows.

:func:`restitution` is that closed form (the roots of the characteristic
polynomial in complex arithmetic, so one formula covers ``zeta`` below, at and
above 1); :func:`dampratio` inverts it. ``tests/plant/test_twin_backlash.py``
measures ``e`` on the twin's slack hinge in MuJoCo.
"""

from __future__ import annotations

import cmath
import functools
import math

from scipy.optimize import brentq

from twin.errors import ParameterError, require_finite

#: Restitution of the critically damped stop (``zeta = 1``): ``e^-2``.
CRITICAL_RESTITUTION = math.exp(-2.0)
_ZETA_RANGE = (1e-3, 1e3)


def _motion(zeta: float, s: float) -> tuple[float, float]:
    """``(p / (v tc), p' / v)`` at ``s = t / tc`` (``zeta != 1``)."""
    root = cmath.sqrt(1.0 - 1.0 / zeta**2)
    l1, l2 = -1.0 + root, -1.0 - root
    e1, e2 = cmath.exp(l1 * s), cmath.exp(l2 * s)
    p = (e1 - e2) / (l1 - l2)
    dp = (l1 * e1 - l2 * e2) / (l1 - l2)
    return p.real, dp.real


def restitution(zeta: float) -> float:
    """Coefficient of restitution of a free impact on MuJoCo's soft limit of damping ratio ``zeta``."""
    require_finite("dampratio", zeta)
    if not zeta > 0:
        raise ParameterError("dampratio", zeta, "a finite number > 0")
    if zeta == 1.0:
        return CRITICAL_RESTITUTION  # p = v t exp(-t/tc): the force 2p'/tc + p/tc^2 vanishes at t = 2 tc

    def force(s: float) -> float:
        p, dp = _motion(zeta, s)
        return 2.0 * dp + p / zeta**2

    # the force starts at 2v > 0 and first crosses zero before the penetration would close
    ds, s = 0.01 * min(1.0, zeta), 0.0
    while force(s + ds) > 0.0:
        s += ds
        if s > 1e4:
            raise ParameterError("dampratio", zeta, "a damping ratio whose contact ends")
    t_star = brentq(force, s, s + ds, xtol=1e-15, rtol=1e-14)
    return -_motion(zeta, t_star)[1]


@functools.lru_cache(maxsize=64)
def dampratio(restitution_coefficient: float) -> float:
    """The damping ratio ``zeta`` whose free impact has restitution ``restitution_coefficient``.

    ``CRITICAL_RESTITUTION`` gives exactly 1 (the critically damped stop).

    Raises
    ------
    ParameterError
        Outside the restitutions of ``zeta`` in [1e-3, 1e3] (``plant.backlash_restitution``).
    """
    e = restitution_coefficient
    require_finite("plant.backlash_restitution", e)
    if math.isclose(e, CRITICAL_RESTITUTION, rel_tol=1e-12, abs_tol=0.0):
        return 1.0
    lo, hi = restitution(_ZETA_RANGE[1]), restitution(_ZETA_RANGE[0])
    if not lo <= e <= hi:
        raise ParameterError("plant.backlash_restitution", e,
                             f"a coefficient of restitution in [{lo:.3g}, {hi:.3g}]")
    log_zeta = brentq(lambda lz: restitution(math.exp(lz)) - e, math.log(_ZETA_RANGE[0]),
                      math.log(_ZETA_RANGE[1]), xtol=1e-13)
    return math.exp(log_zeta)
