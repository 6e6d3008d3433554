"""Step-response metrics of one run (docs/run-folder.md, ``metrics.json``).

The response is the load-disc angle ``theta_l(t)`` to a step of the reference
from the initial angle ``y0 = theta_l[0]`` to ``r`` at ``t[0]``; the step size
is ``s = r - y0`` and the error ``e = r - theta_l``. Definitions:

``settling_time_s``
    Time from ``t[0]`` after which ``|e| <= band * |s|`` (``band = 0.02``)
    holds to the end of the record. The instant is the last crossing of
    ``|e|`` down through the band edge, linearly interpolated between the two
    samples around it (error ``O(dt^2)``). ``None`` (JSON ``null``) if the
    response leaves the band anywhere in the tail (the last 20 % of the
    record, below): it did not settle within the record. Requiring the whole
    tail in the band keeps a limit cycle that happens to pass through the
    band at the last sample from counting as settled.
``overshoot_pct``
    ``100 * max(0, max((theta_l - r) sgn(s))) / |s|``: the largest excursion
    beyond the reference in the direction of the step, in percent of the step.
``steady_state_error_rad``
    Mean of ``e = r - theta_l`` over the tail (the last ``tail = 20 %`` of the
    record's duration), signed: positive when the load stops short of ``r``.
    The mean (trapezoidal, time-weighted) of a limit cycle is its offset.
``iae``
    ``integral |e| dt`` over the record (trapezoidal rule), rad s.
``peak_torque_nm``
    ``max |tau|`` over the record, N m.
``limit_cycle_pp_rad``
    The oscillation of ``theta_l`` over the tail (last 20 %), rad: the
    smaller of its largest rise (``theta_l(t2) - theta_l(t1)``, ``t1 < t2``)
    and its largest fall (``theta_l(t1) - theta_l(t2)``). An oscillation
    with at least one whole period in the tail gives its peak-to-peak; a
    one-way creep gives 0, however far it goes (it shows in
    ``tail_drift_rad``). A creep with an oscillation on it gives about the
    oscillation's peak-to-peak.
``tail_drift_rad``
    ``theta_l`` at the end minus ``theta_l`` at the start of the tail, rad,
    signed: the one-way creep over the steady-state window.

The tail is the samples with ``t >= t[-1] - tail (t[-1] - t[0])``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from twin.errors import ParameterError

SETTLING_BAND = 0.02  # fraction of the step size (the 2 % band)
TAIL_FRACTION = 0.2  # last 20 % of the record for the steady state and the limit cycle


@dataclass(frozen=True)
class StepMetrics:
    """The step metrics of one ``controller x plant x case`` run (module docstring)."""

    settling_time_s: float | None  # s after the step; None: not settled within the record
    overshoot_pct: float  # % of the step size
    steady_state_error_rad: float  # rad, signed mean of r - theta_l over the tail
    iae: float  # rad s
    peak_torque_nm: float  # N m
    limit_cycle_pp_rad: float  # rad, oscillation of theta_l over the tail (0 for a one-way creep)
    tail_drift_rad: float  # rad, theta_l(end) - theta_l(start of the tail)

    @property
    def settled(self) -> bool:
        """Whether the response settled in the band within the record."""
        return self.settling_time_s is not None

    def to_dict(self) -> dict:
        """The metrics as plain floats (``None`` for not settled), in field order; JSON-safe."""
        return {f.name: (None if getattr(self, f.name) is None else float(getattr(self, f.name)))
                for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict) -> "StepMetrics":
        """Inverse of :meth:`to_dict`; refuses missing or unknown keys."""
        names = [f.name for f in fields(cls)]
        if not isinstance(data, dict) or sorted(data) != sorted(names):
            raise ParameterError("metrics", data, "an object with the keys " + ", ".join(names))
        return cls(**data)


METRIC_KEYS = tuple(f.name for f in fields(StepMetrics))

#: Each metric in words and its unit, for a person (the terminal summaries), in :data:`METRIC_KEYS` order.
METRIC_WORDS = {
    "settling_time_s": ("settling time (2 % band)", "s"),
    "overshoot_pct": ("overshoot", "%"),
    "steady_state_error_rad": ("steady-state error", "rad"),
    "iae": ("integral of |error|", "rad s"),
    "peak_torque_nm": ("peak torque", "N m"),
    "limit_cycle_pp_rad": ("oscillation peak to peak", "rad"),
    "tail_drift_rad": ("drift over the tail", "rad"),
}


def _as_signal(name: str, value, n: int | None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a 1-D array of numbers") from None
    if a.ndim != 1 or a.size < 2:
        raise ParameterError(name, f"array of shape {a.shape}", "a 1-D array of at least 2 samples")
    if n is not None and a.size != n:
        raise ParameterError(name, f"{a.size} samples", f"{n} samples, as many as t")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "non-finite samples", "finite samples (a diverged run has no metrics)")
    return a


def settling_time(t: np.ndarray, error: np.ndarray, bound: float) -> float | None:
    """Time from ``t[0]`` after which ``|error| <= bound`` to the end; ``None`` if never.

    The crossing is interpolated linearly between the last sample outside the
    band and the first one after it.
    """
    outside = np.flatnonzero(np.abs(error) > bound)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    if i == len(t) - 1:
        return None
    a, b = abs(error[i]) - bound, abs(error[i + 1]) - bound  # a > 0 >= b
    t_cross = t[i] + (t[i + 1] - t[i]) * a / (a - b)
    return float(t_cross - t[0])


def oscillation(y: np.ndarray) -> float:
    """The smaller of the largest rise and the largest fall of ``y`` in time order (0 if monotone)."""
    rise = float(np.max(y - np.minimum.accumulate(y)))
    fall = float(np.max(np.maximum.accumulate(y) - y))
    return min(rise, fall)


def step_metrics(*, t, reference: float, theta_l, tau,
                 band: float = SETTLING_BAND, tail: float = TAIL_FRACTION) -> StepMetrics:
    """The :class:`StepMetrics` of a step response (definitions in the module docstring).

    Parameters
    ----------
    t
        Sample instants, s, strictly increasing; the step is at ``t[0]``.
    reference
        The step's target ``r`` for ``theta_l``, rad.
    theta_l
        Load-disc angle at ``t``, rad; ``theta_l[0]`` is the step's start.
    tau
        Motor torque at ``t``, N m.
    band
        Settling band as a fraction of the step size (0.02).
    tail
        Fraction of the record's duration that is the steady state (0.2).

    Raises
    ------
    ParameterError
        Signals of different lengths, fewer than 2 samples, non-finite values,
        ``t`` not strictly increasing, a zero step, ``band`` or ``tail`` outside (0, 1).
    """
    t = _as_signal("t", t, None)
    y = _as_signal("theta_l", theta_l, t.size)
    u = _as_signal("tau", tau, t.size)
    if not np.all(np.diff(t) > 0):
        raise ParameterError("t", "non-increasing samples", "strictly increasing sample instants")
    if isinstance(reference, bool) or not isinstance(reference, (int, float, np.floating)) \
            or not math.isfinite(reference):
        raise ParameterError("reference", reference, "a finite angle in rad")
    for name, value in (("band", band), ("tail", tail)):
        if not (isinstance(value, (int, float)) and 0.0 < value < 1.0):
            raise ParameterError(name, value, "a fraction in (0, 1)")
    r = float(reference)
    step = r - y[0]
    if step == 0.0:
        raise ParameterError("reference", reference, f"different from theta_l[0] = {y[0]!r} (a step)")
    e = r - y
    in_tail = t >= t[-1] - tail * (t[-1] - t[0])
    t_tail, y_tail = t[in_tail], y[in_tail]
    if t_tail.size >= 2:
        ess = float(np.trapezoid(e[in_tail], t_tail) / (t_tail[-1] - t_tail[0]))
    else:
        ess = float(e[-1])
    t_settle = settling_time(t, e, band * abs(step))
    if t_settle is not None and t[0] + t_settle > t_tail[0]:
        t_settle = None  # still leaving the band in the steady-state window
    return StepMetrics(
        settling_time_s=t_settle,
        overshoot_pct=float(100.0 * max(0.0, float(np.max((y - r) * math.copysign(1.0, step))))
                            / abs(step)),
        steady_state_error_rad=ess,
        iae=float(np.trapezoid(np.abs(e), t)),
        peak_torque_nm=float(np.max(np.abs(u))),
        limit_cycle_pp_rad=oscillation(y_tail),
        tail_drift_rad=float(y_tail[-1] - y_tail[0]),
    )


def trajectory_metrics(trajectory, **kwargs) -> StepMetrics:
    """:func:`step_metrics` of a :class:`~twin.runs.trajectory.Trajectory` (target ``ref[-1]``)."""
    return step_metrics(t=trajectory.t, reference=float(trajectory.ref[-1]),
                        theta_l=trajectory.theta_l, tau=trajectory.tau, **kwargs)
