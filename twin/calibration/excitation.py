"""An open-loop identification excitation: named torque segments to play on the machine.

The profile is a motor torque sampled at the scenario's control period (held
over each period, as the twin's loop and a real amplifier hold it), made of
four named segments, each chosen for what it makes visible in the two encoder
angles:

``rest``
    Zero torque at the start: the log begins at rest (the state the fit
    starts from) and the encoders' zero is read.
``ramps``
    One slow triangular cycle ``0 -> +A_r -> 0 -> -A_r -> 0``: the torque
    crosses the breakaway level in both directions at low speed (static and
    Coulomb friction, the Stribeck velocity, the bristle stiffness in the
    presliding before each breakaway) and every reversal opens and closes the
    backlash while the load sticks (the lost motion ``2 alpha``).
``steps``
    ``+A, 0, -A, 0``, each held ``step_fraction duration / 4``: the belt
    mode rings after each edge (K_L, the belt damping), the backlash is crossed
    with impacts.
``chirp``
    ``A sin(phi(t))`` with the frequency swept linearly over ``band``
    (rad/s), faded in and out over 10 % of its length (a Tukey window): it
    covers the belt mode at every corner of the inertia box (the band is
    checked against them), the viscous and inertial terms.

Its settings are the scenario's ``[excitation]`` table (:class:`ExcitationSettings`);
``belt-twin excite`` writes the profile and plays it on the prior twin to state
the travel it needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.errors import ParameterError, require_positive
from twin.scenario.excitation_settings import ExcitationSettings, REST_DURATION

SEGMENTS = ("rest", "ramps", "steps", "chirp")
CHIRP_TAPER = 0.1  # fraction of the chirp faded in and out (Tukey window)


@dataclass(frozen=True)
class Segment:
    """One named part of the profile, ``[start, end)`` in s."""

    name: str
    start: float
    end: float


@dataclass(frozen=True, eq=False)
class Excitation:
    """The profile: torque ``tau[k]`` held over ``[t[k], t[k] + sample_time)``, and its segments."""

    t: np.ndarray
    tau: np.ndarray
    sample_time: float
    segments: tuple[Segment, ...]

    def segment_of(self, name: str) -> Segment:
        """The segment called ``name``."""
        for s in self.segments:
            if s.name == name:
                return s
        raise ParameterError("segment", name, "one of " + ", ".join(SEGMENTS))

    def to_csv_bytes(self) -> bytes:
        """``t,tau`` (s, N m), one line per control period, ``repr`` precision."""
        lines = ["t,tau"] + [f"{t!r},{u!r}" for t, u in zip(self.t.tolist(), self.tau.tolist())]
        return ("\n".join(lines) + "\n").encode()


def check_band_covers(settings: ExcitationSettings, modes: dict[str, float]) -> None:
    """Refuse a chirp band that misses the belt mode of any case in ``modes`` (rad/s)."""
    low, high = min(modes.values()), max(modes.values())
    if not (settings.band[0] < low and high < settings.band[1]):
        raise ParameterError("excitation.band", list(settings.band),
                             f"a band containing the belt mode at every corner of the box "
                             f"({low:.1f} to {high:.1f} rad/s)")


def excitation_profile(settings: ExcitationSettings, *, sample_time: float, torque_limit: float) -> Excitation:
    """The torque profile of ``settings`` at the control period ``sample_time`` (s).

    Raises
    ------
    ParameterError
        An amplitude beyond ``torque_limit``, a segment shorter than ten periods,
        or a chirp band above the Nyquist frequency ``pi / sample_time``.
    """
    require_positive("control_period", sample_time)
    for name in ("ramp_amplitude", "amplitude"):
        value = getattr(settings, name)
        if value > torque_limit:
            raise ParameterError(f"excitation.{name}", value, f"<= the torque limit {torque_limit:g} N m")
    if settings.band[1] >= 0.5 * math.pi / sample_time:
        raise ParameterError("excitation.band", list(settings.band),
                             "a top frequency below half the Nyquist frequency, "
                             f"{0.5 * math.pi / sample_time:.4g} rad/s")
    n = int(round(settings.duration / sample_time))
    t = np.arange(n) * sample_time
    body = settings.duration - REST_DURATION
    ends = np.cumsum([REST_DURATION, settings.ramp_fraction * body, settings.step_fraction * body])
    bounds = (0.0, *ends.tolist(), settings.duration)
    segments = tuple(Segment(name, bounds[i], bounds[i + 1]) for i, name in enumerate(SEGMENTS))
    for s in segments:
        if s.end - s.start < 10 * sample_time:
            raise ParameterError("excitation.duration", settings.duration,
                                 f"a length that gives the {s.name} segment at least 10 control periods")
    tau = np.zeros(n)
    ramps, steps, chirp = segments[1], segments[2], segments[3]

    sel = (t >= ramps.start) & (t < ramps.end)
    phase = (t[sel] - ramps.start) / (ramps.end - ramps.start)  # 0..1: one triangular cycle
    tri = np.where(phase < 0.25, 4 * phase, np.where(phase < 0.75, 2 - 4 * phase, 4 * phase - 4))
    tau[sel] = settings.ramp_amplitude * tri

    sel = (t >= steps.start) & (t < steps.end)
    quarter = np.minimum(((t[sel] - steps.start) / (steps.end - steps.start) * 4).astype(int), 3)
    tau[sel] = settings.amplitude * np.array([1.0, 0.0, -1.0, 0.0])[quarter]

    sel = (t >= chirp.start) & (t < chirp.end)
    length = chirp.end - chirp.start
    s = t[sel] - chirp.start
    w0, w1 = settings.band
    phi = w0 * s + 0.5 * (w1 - w0) / length * s**2
    x = s / length
    taper = CHIRP_TAPER
    window = np.where(x < taper / 2, 0.5 * (1 - np.cos(2 * np.pi * x / taper)),
                      np.where(x > 1 - taper / 2, 0.5 * (1 - np.cos(2 * np.pi * (1 - x) / taper)), 1.0))
    tau[sel] = settings.amplitude * window * np.sin(phi)
    tau.setflags(write=False)
    t.setflags(write=False)
    return Excitation(t=t, tau=tau, sample_time=float(sample_time), segments=segments)
