"""MuJoCo's ``mjtIntegrator`` for the scenario's :class:`~twin.scenario.integration.Integrator`
(kept out of the scenario, which loads without MuJoCo).
"""

from __future__ import annotations

from twin.scenario.integration import Integrator


def mujoco_integrator(value: Integrator):
    """MuJoCo's ``mjtIntegrator`` for ``value`` (mujoco imported here: scenarios load without it)."""
    import mujoco

    names = {Integrator.IMPLICITFAST: "mjINT_IMPLICITFAST", Integrator.RK4: "mjINT_RK4"}
    return getattr(mujoco.mjtIntegrator, names[Integrator(value)])
