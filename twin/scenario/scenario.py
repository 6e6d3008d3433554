"""A scenario: the plant, the inertia box, the reference and the run settings.

A scenario is the whole input of a run. ``save_scenario`` writes every field,
resolved, to TOML; ``load_scenario`` reads it back (unknown keys refused) and a
saved scenario loads back equal.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from controllers.spec import DesignSpec
from twin.errors import ParameterError, require_finite, require_positive
from twin.scenario.calibration_settings import CalibrationSettings
from twin.scenario.comparison_settings import ComparisonSettings
from twin.scenario.excitation_settings import ExcitationSettings
from twin.scenario.integration import Integrator, integrator
from twin.scenario.parameters import InertiaBox, PlantParams
from twin.scenario.tomlio import dataclass_from_dict, dataclass_to_dict, read_toml, write_toml_atomic
from twin.scenario.validation_settings import ValidationSettings


class LuGreMode(enum.StrEnum):
    """How the reduced model computes the bristle dynamics."""

    NONLINEAR = "nonlinear"  # eq. 17-19 with the Stribeck curve
    LINEAR = "linear"  # the paper's first-order lag, eq. 22-23
    OFF = "off"  # no LuGre friction (viscous only)


@dataclass(frozen=True)
class Effects:
    """Physical effects the reduced linear model lacks; each can be switched off.

    With every field ``False`` the twin reproduces the reduced linear model
    without friction states, driven by a continuous, exact, unsaturated
    state feedback.
    """

    idler_inertia: bool = True  # the idler as its own body (off: lumped into the drive)
    drive_belt_compliance: bool = True  # drive-to-idler belt as a spring (off: rigid)
    belt_damping: bool = True  # damping c_12 of the idler-to-load belt
    physical_backlash: bool = True  # slack hinge with impacts (off: engaged, no slack)
    lugre: bool = True  # native LuGre friction on both discs (off: none)
    torque_saturation: bool = True  # motor torque limited to plant.torque_limit
    encoder_quantization: bool = True  # angles read in encoder counts, velocities estimated
    sampling: bool = True  # controller sampled at control_period (off: every physics step)

    def __post_init__(self):
        for name, value in vars(self).items():
            if not isinstance(value, bool):
                raise ParameterError(name, value, "true or false")

    @classmethod
    def none(cls) -> "Effects":
        """Every extra effect off: the consistent twin."""
        return cls(**{name: False for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class ReducedOptions:
    """Which nonlinearities the reduced model's ODE keeps."""

    dead_zone: bool = True  # backlash as the dead zone of eq. 11 (off: engaged)
    lugre: LuGreMode = LuGreMode.NONLINEAR

    def __post_init__(self):
        if not isinstance(self.dead_zone, bool):
            raise ParameterError("dead_zone", self.dead_zone, "true or false")
        try:
            object.__setattr__(self, "lugre", LuGreMode(self.lugre))
        except ValueError:
            raise ParameterError(
                "lugre", self.lugre, "one of " + ", ".join(m.value for m in LuGreMode)
            ) from None


#: Most physics steps one run may take (100 s at the default 1e-4 s step): the work of a run and
#: its trajectory's memory (at most one row per step while it is recorded, a tuple of ten floats:
#: 368 bytes measured with tracemalloc, 0.37 GB) are bounded by it.
MAX_RUN_STEPS = 1_000_000


def check_run_length(name: str, duration: float, physics_timestep: float) -> None:
    """Refuse a run longer than :data:`MAX_RUN_STEPS` physics steps (before anything is allocated).

    Raises
    ------
    ParameterError
        ``name``: more than ``MAX_RUN_STEPS`` steps of ``physics_timestep`` (100 s at 1e-4 s).
    """
    if not duration / physics_timestep <= MAX_RUN_STEPS:
        raise ParameterError(name, duration,
                             f"at most {MAX_RUN_STEPS} physics steps of {physics_timestep} s per run "
                             f"(duration <= {MAX_RUN_STEPS * physics_timestep:g} s)")


def _is_multiple(sample_time: float, step: float) -> bool:
    n = round(sample_time / step)
    return n >= 1 and math.isclose(n * step, sample_time, rel_tol=1e-9, abs_tol=0.0)


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs; re-running a saved scenario gives the same numbers."""

    name: str = "paper"
    plant: PlantParams = field(default_factory=PlantParams)
    box: InertiaBox = field(default_factory=InertiaBox)
    reference: float = math.pi / 2  # rad, step of the load-disc angle (paper section 4)
    duration: float = 5.0  # s
    control_period: float = 1e-3  # s, sample period of the controller (assumed)
    # s, MuJoCo timestep and reduced-model step of the reference runs (reproduce, simulate, design
    # checks, validate's consistency and budget); chosen by `belt-twin convergence` (docs/physics-step.md)
    physics_timestep: float = 1e-4
    physics_integrator: Integrator = Integrator.IMPLICITFAST  # MuJoCo's integrator of those runs
    effects: Effects = field(default_factory=Effects)
    reduced: ReducedOptions = field(default_factory=ReducedOptions)
    design: DesignSpec = field(default_factory=DesignSpec)  # controller weights and bounds
    validation: ValidationSettings = field(default_factory=ValidationSettings)  # belt-twin validate
    comparison: ComparisonSettings = field(default_factory=ComparisonSettings)  # effort-matched designs
    excitation: ExcitationSettings = field(default_factory=ExcitationSettings)  # belt-twin excite
    calibration: CalibrationSettings = field(default_factory=CalibrationSettings)  # belt-twin calibrate

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ParameterError("name", self.name, "a non-empty name without '/'")
        require_finite("reference", self.reference)
        if self.reference == 0:
            raise ParameterError("reference", self.reference, "a non-zero step in rad")
        require_positive("duration", self.duration)
        require_positive("control_period", self.control_period)
        require_positive("physics_timestep", self.physics_timestep)
        object.__setattr__(self, "physics_integrator", integrator(self.physics_integrator))
        if not _is_multiple(self.control_period, self.physics_timestep):
            raise ParameterError(
                "control_period", self.control_period,
                f"a whole multiple of physics_timestep = {self.physics_timestep}",
            )
        mc_step = self.validation.monte_carlo.physics_timestep
        if not _is_multiple(self.control_period, mc_step):
            raise ParameterError(
                "validation.monte_carlo.physics_timestep", mc_step,
                f"a step that divides control_period = {self.control_period}",
            )
        if self.duration < self.control_period:
            raise ParameterError("duration", self.duration, f">= control_period = {self.control_period}")
        check_run_length("duration", self.duration, self.physics_timestep)
        reflected = self.plant.J_idler_reflected
        if not self.box.J_d_star[0] > reflected:  # J_d* = J_d + J_p/g_di^2 with J_d > 0 (eq. 6)
            raise ParameterError("box.J_d_star", self.box.J_d_star,
                                 f"low > J_p/g_di^2 = {reflected:.6g} (the idler reflected, eq. 6)")

    def monte_carlo_scenario(self) -> "Scenario":
        """This scenario at the Monte Carlo's physics step and integrator (``[validation.monte_carlo]``)."""
        mc = self.validation.monte_carlo
        return replace(self, physics_timestep=mc.physics_timestep, physics_integrator=mc.physics_integrator)

    @property
    def control_substeps(self) -> int:
        """Physics steps per control period (exact: checked on construction)."""
        return round(self.control_period / self.physics_timestep)


def scenario_to_dict(scenario: Scenario) -> dict:
    """Every field of ``scenario``, resolved, as plain TOML-ready values."""
    return dataclass_to_dict(scenario)


def scenario_from_dict(data: dict) -> Scenario:
    """A :class:`Scenario` from a dict; unknown keys and bad values raise :class:`ParameterError`."""
    return dataclass_from_dict(Scenario, data)


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (missing keys take their defaults)."""
    return scenario_from_dict(read_toml(path, name="scenario"))


def save_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` to ``path`` atomically, every field resolved."""
    write_toml_atomic(scenario_to_dict(scenario), path)
