"""The plant's LuGre bristle dynamics as the controllers take them (:class:`~controllers.runtime.BristleCurve`).

One curve per disc (drive, load), from the plant's LuGre parameters: the
runtime controller's LuGre observer runs it, the loop certificate linearizes
it (:mod:`twin.design.loop_models`).
"""

from __future__ import annotations

from controllers.runtime import BristleCurve
from twin.scenario.parameters import PlantParams


def bristle_curves(plant: PlantParams) -> tuple[BristleCurve, BristleCurve]:
    """The plant's LuGre bristle dynamics (drive, load) for the controller's observer."""
    return tuple(BristleCurve(sigma0=f.sigma0, coulomb=f.coulomb, static=f.static,
                              stribeck_velocity=f.stribeck_velocity, stribeck_exponent=f.stribeck_exponent)
                 for f in (plant.lugre_drive, plant.lugre_load))
