"""The scenario's ``[excitation]`` section: the settings of ``belt-twin excite``'s profile
(:mod:`twin.calibration.excitation`).
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.errors import ParameterError, require_finite, require_positive

REST_DURATION = 0.1  # s of zero torque before the ramps


@dataclass(frozen=True)
class ExcitationSettings:
    """The ``[excitation]`` section of a scenario: the identification profile's settings.

    Defaults: 12 s (a 4.8 s ramp cycle, 2.4 s of steps, a 4.7 s chirp), ramps to
    0.08 N m (2.5 times the prior's breakaway torque at the drive,
    ``F_s,d + F_s,l / g_dl``), steps and chirp at 0.15 N m (30 % of the torque
    limit), chirp band 30-65 rad/s around the belt mode (39-51 rad/s at the
    box's corners), load travel stated up to 50 rad.
    """

    duration: float = 12.0  # s, the whole profile
    ramp_amplitude: float = 0.08  # N m, peak of the slow ramps
    amplitude: float = 0.15  # N m, the steps and the chirp
    band: tuple[float, float] = (30.0, 65.0)  # rad/s, chirp start and end frequency
    ramp_fraction: float = 0.4  # of duration after the rest
    step_fraction: float = 0.2  # of duration after the rest; the chirp takes the rest
    max_travel: float = 50.0  # rad, largest |theta_l| the prior twin may need

    def __post_init__(self):
        require_positive("excitation.duration", self.duration)
        for name in ("ramp_amplitude", "amplitude", "max_travel"):
            require_positive(f"excitation.{name}", getattr(self, name))
        band = self.band
        if not isinstance(band, (tuple, list)) or len(band) != 2:
            raise ParameterError("excitation.band", band, "a pair [low, high] in rad/s")
        for i, w in enumerate(band):
            require_positive(f"excitation.band[{i}]", w)
        if not band[0] < band[1]:
            raise ParameterError("excitation.band", list(band), "low < high (rad/s)")
        object.__setattr__(self, "band", (float(band[0]), float(band[1])))
        for name in ("ramp_fraction", "step_fraction"):
            value = getattr(self, name)
            require_finite(f"excitation.{name}", value)
            if not 0.0 < value < 1.0:
                raise ParameterError(f"excitation.{name}", value, "a fraction in (0, 1)")
        if not self.ramp_fraction + self.step_fraction < 1.0:
            raise ParameterError("excitation.step_fraction", self.step_fraction,
                                 f"< 1 - ramp_fraction = {1.0 - self.ramp_fraction:g} (the chirp needs time)")
        if not self.duration > 2.0 * REST_DURATION:
            raise ParameterError("excitation.duration", self.duration, f"> {2.0 * REST_DURATION:g} s")
