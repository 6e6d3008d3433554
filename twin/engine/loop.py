"""How a controller meets a plant: the loop settings of a scenario, in one place.

:class:`LoopSettings` resolves the scenario's loop effects (sampling, torque
saturation, encoder quantization, the bristle observer) into the sample time,
the physics steps per sample, the number of samples, the torque limit and the
encoder resolution that every backend of the engine runs with, and makes the
runtime controller of a design under them. :class:`PlantKind` names the two
plants (the MuJoCo twin, the reduced model); the divergence limits
(:data:`RUNAWAY_ANGLE`, :data:`WARNING_CHECK_SAMPLES`) are shared by the scalar
and the batched loop so that both stop a run at the same sample, for the same cause.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from controllers.design import Design
from controllers.runtime import BristleCurve, RuntimeController, VelocitySource
from twin.errors import ParameterError
from twin.design.bristle import bristle_curves
from twin.scenario import Effects, Scenario

# A load angle this far from the reference is a runaway, not a transient (rad).
RUNAWAY_ANGLE = 100.0
# MuJoCo's warning counters are read every this many samples (reading them costs
# ~0.3 ms) and after the last; a warning is reported with that window.
WARNING_CHECK_SAMPLES = 50


class PlantKind(enum.StrEnum):
    """Which plant a run drives."""

    TWIN = "twin"
    REDUCED = "reduced"


def as_plant_kind(name: str) -> PlantKind:
    """The :class:`PlantKind` called ``name``; :class:`ParameterError` otherwise."""
    try:
        return PlantKind(name)
    except ValueError:
        raise ParameterError("plant_kind", name, "one of " + ", ".join(p.value for p in PlantKind)) from None


@dataclass(frozen=True)
class LoopSettings:
    """How the controller meets the plant, resolved from a scenario's loop effects."""

    sample_time: float  # s
    substeps: int  # physics steps per control sample
    samples: int  # control samples after t = 0
    torque_limit: float | None  # N m, None: unsaturated
    encoder_resolution: float | None  # rad per count, None: exact angles and velocities
    bristle_friction: tuple[BristleCurve, BristleCurve] | None  # LuGre observer; None: eq. 22 filter

    @classmethod
    def from_scenario(cls, scenario: Scenario, effects: Effects) -> "LoopSettings":
        substeps = scenario.control_substeps if effects.sampling else 1
        sample_time = scenario.physics_timestep * substeps
        return cls(
            sample_time=sample_time, substeps=substeps, samples=int(round(scenario.duration / sample_time)),
            torque_limit=scenario.plant.torque_limit if effects.torque_saturation else None,
            encoder_resolution=scenario.plant.encoder_resolution if effects.encoder_quantization else None,
            bristle_friction=(bristle_curves(scenario.plant)
                              if scenario.design.bristle_observer == "lugre" else None),
        )

    def controller(self, design: Design) -> RuntimeController:
        """A fresh runtime controller for ``design`` under these settings."""
        velocity = VelocitySource.EXACT if self.encoder_resolution is None else VelocitySource.ESTIMATED
        return design.runtime_controller(torque_limit=self.torque_limit, velocity=velocity,
                                         sample_time=self.sample_time,
                                         bristle_friction=self.bristle_friction)


def effects_label(effects: Effects) -> str:
    """Short text naming the effects that are on (``none`` when all are off)."""
    on = [name for name, value in vars(effects).items() if value]
    return ", ".join(on) if on else "none"
