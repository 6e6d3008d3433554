"""The ``[calibration]`` section of a scenario: what ``belt-twin calibrate`` fits, and how.

Plain frozen dataclasses (no heavy imports: :mod:`twin.scenario` imports this
module). ``source_log`` is empty on a prior and names the log on a
calibrated scenario (with ``fitted``, the parameters that were fitted)::

    [calibration]
    parameters = ["K_L", "c_belt", "backlash", "c_d", "c_l", ...]
    bound_factor = 5.0
    interval_fraction = 0.1
    max_iterations = 40
    finite_difference_step = 1e-4
    min_samples = 500
    sample_time_tolerance = 0.01
    source_log = ""
    fitted = []

Why the defaults are what they are:

``bound_factor = 5``
    Each parameter is searched within ``[prior / 5, prior * 5]``: the assumed
    friction levels may be off by several times, a catalogue stiffness not by
    more. A fit that ends on a bound is flagged, never silently accepted.
``interval_fraction = 0.1``
    A parameter whose 95 % interval half-width exceeds 10 % of its estimate
    is reported as not identified by the log.
``finite_difference_step = 1e-4``
    Relative step of the finite-difference Jacobian. The twin's rollout is
    smooth in its parameters only between events (stick-slip transitions,
    impacts at the backlash); a step far above the rounding level (1e-8) and far
    below the parameters' uncertainty (1e-2) averages over those.
``min_samples = 500``
    0.5 s at the 1 ms control period: fewer samples cannot hold a breakaway
    and a belt-mode period for several parameters.
``sample_time_tolerance = 0.01``
    Each sample interval of a log must be the control period within 1 %.
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.errors import ParameterError, require_finite, require_positive

# Every parameter ``calibrate`` can fit, by its name in the scenario (``plant.`` and ``box.``
# omitted); the order is the order of every table and vector of the fit.
FITTABLE = (
    "K_L", "c_belt", "backlash", "c_d", "c_l",
    "lugre_drive.coulomb", "lugre_drive.static", "lugre_drive.stribeck_velocity", "lugre_drive.sigma0",
    "lugre_load.coulomb", "lugre_load.static", "lugre_load.stribeck_velocity", "lugre_load.sigma0",
    "J_l",
)
DEFAULT_PARAMETERS = (
    "K_L", "c_belt", "backlash", "c_d", "c_l",
    "lugre_drive.coulomb", "lugre_drive.static", "lugre_drive.stribeck_velocity",
    "lugre_load.coulomb", "lugre_load.static", "lugre_load.stribeck_velocity",
)


def check_parameter_names(name: str, names) -> tuple[str, ...]:
    """``names`` as a tuple of known, distinct fittable parameters (else :class:`ParameterError`)."""
    if isinstance(names, str) or not isinstance(names, (tuple, list)) or not names:
        raise ParameterError(name, names, "a non-empty list of parameter names")
    for n in names:
        if n not in FITTABLE:
            raise ParameterError(name, n, "one of " + ", ".join(FITTABLE))
    if len(set(names)) != len(names):
        raise ParameterError(name, list(names), "each parameter named once")
    return tuple(names)


#: The most optimizer iterations per part of the log a fit may ask for.
MAX_ITERATIONS = 1000


@dataclass(frozen=True)
class CalibrationSettings:
    """What ``belt-twin calibrate`` fits and when it calls a parameter identified (module docstring)."""

    RENAMED_KEYS = {"period_tolerance": "sample_time_tolerance"}  # settings files of earlier versions

    parameters: tuple[str, ...] = DEFAULT_PARAMETERS
    bound_factor: float = 5.0
    interval_fraction: float = 0.1
    max_iterations: int = 40
    finite_difference_step: float = 1e-4
    min_samples: int = 500
    sample_time_tolerance: float = 0.01
    source_log: str = ""  # the log a calibrated scenario was fitted to ("" on a prior)
    fitted: tuple[str, ...] = ()  # the parameters fitted to it

    def __post_init__(self):
        object.__setattr__(self, "parameters", check_parameter_names("calibration.parameters", self.parameters))
        if self.fitted:
            object.__setattr__(self, "fitted", check_parameter_names("calibration.fitted", self.fitted))
        require_positive("calibration.bound_factor", self.bound_factor)
        if not self.bound_factor > 1.0:
            raise ParameterError("calibration.bound_factor", self.bound_factor, "a factor > 1")
        require_positive("calibration.interval_fraction", self.interval_fraction)
        require_positive("calibration.finite_difference_step", self.finite_difference_step)
        require_finite("calibration.sample_time_tolerance", self.sample_time_tolerance)
        if not 0.0 < self.sample_time_tolerance < 0.5:
            raise ParameterError("calibration.sample_time_tolerance", self.sample_time_tolerance,
                                 "a fraction in (0, 0.5)")
        for name, low in (("max_iterations", 1), ("min_samples", 10)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParameterError(f"calibration.{name}", value, f"a whole number >= {low}")
        if self.max_iterations > MAX_ITERATIONS:
            raise ParameterError("calibration.max_iterations", self.max_iterations,
                                 f"a whole number in 1..{MAX_ITERATIONS} (each iteration replays the log)")
        if not isinstance(self.source_log, str):
            raise ParameterError("calibration.source_log", self.source_log, "a path as text")

    @property
    def calibrated(self) -> bool:
        """Whether the scenario carries fitted values (``source_log`` set)."""
        return bool(self.source_log)
