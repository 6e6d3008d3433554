"""The plant's LuGre bristle curves for the runtime controller's observer.

The sampled closed loop itself is the engine's (:mod:`twin.engine.scalar`,
:mod:`twin.engine.batch`); the loop settings that use these curves are
:class:`twin.engine.loop.LoopSettings`.
"""

from __future__ import annotations

from controllers.runtime import BristleCurve
from twin.scenario.parameters import PlantParams


def bristle_curves(plant: PlantParams) -> tuple[BristleCurve, BristleCurve]:
    """The plant's LuGre bristle dynamics (drive, load) for the controller's observer."""
    return tuple(BristleCurve(sigma0=f.sigma0, coulomb=f.coulomb, static=f.static,
                              stribeck_velocity=f.stribeck_velocity, stribeck_exponent=f.stribeck_exponent)
                 for f in (plant.lugre_drive, plant.lugre_load))
