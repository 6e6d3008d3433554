"""The paper's claims (section 4) turned into measured verdicts.

Each claim is judged on one controller, one plant and one case, from the
run's metrics and trajectories; the verdict names the controller, states the
definition it tests and gives the measured numbers.

1. *H-infinity converges to pi/2 asymptotically and earlier than robust LQ*,
   judged on ``hinf``: it settles in the 2 % band with an overshoot below the
   band (an asymptotic approach), and its settling time is below
   ``robust_lq``'s.
2. *The influence of the backlash is suppressed*, judged on ``hinf``: the
   load neither oscillates in the gap nor stops off target by a backlash's
   worth: the tail's oscillation (``limit_cycle_pp_rad``, which a one-way
   creep does not count) and the steady-state error are both below
   ``BACKLASH_FRACTION`` of the half gap alpha.
3. *Friction occurs at start*, judged on ``hinf``: the friction acts during
   the first part of the manoeuvre, not after it. The paper's Figure 8 shows
   the friction's transients at the start of the step; a disc at rest may go
   on *holding* a static friction torque afterwards, which does no work. So
   the measure is the energy each disc's friction dissipates,
   ``integral |F(t) omega(t)| dt``: the claim holds when, on both discs,
   ``WORK_SHARE`` (90 %) of it is dissipated within the first
   ``START_FRACTION`` (20 %) of the run. The instant that share is reached
   (``t90``) is the measured number.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from twin.metrics import SETTLING_BAND, StepMetrics
from twin.trajectory import Trajectory

JUDGED = "hinf"  # the paper's proposed design: the claims are about it
BACKLASH_FRACTION = 0.1  # of alpha: the load's residual oscillation/offset that counts as "suppressed"
START_FRACTION = 0.2  # of the run: where "at the start" ends
WORK_SHARE = 0.9  # of the friction's dissipated energy: the friction has "occurred"


@dataclass(frozen=True)
class Verdict:
    """One claim judged on one controller, plant and case: the definition, the outcome, the numbers."""

    claim: str
    controller: str  # the controller judged
    plant: str
    case: str
    definition: str  # what was tested, in words
    holds: bool
    measured: str  # the deciding numbers, short (the terminal's line)
    evidence: str  # every number, with the other controllers for context (the report)


def _settling(m: StepMetrics) -> str:
    return "not settled" if not m.settled else f"{m.settling_time_s:.3f} s"


def converges_earlier(metrics: Mapping[str, StepMetrics], *, plant: str, case: str) -> Verdict:
    """Claim 1 from the ``hinf`` and ``robust_lq`` metrics of one plant and case."""
    h, lq = metrics[JUDGED], metrics["robust_lq"]
    asymptotic = h.settled and h.overshoot_pct <= 100 * SETTLING_BAND
    earlier = h.settled and (not lq.settled or h.settling_time_s < lq.settling_time_s)
    return Verdict(
        "H-infinity converges to the reference asymptotically and earlier than robust LQ",
        JUDGED, plant, case,
        f"settles in the {100 * SETTLING_BAND:g} % band with at most {100 * SETTLING_BAND:g} % overshoot, "
        "sooner than robust_lq",
        bool(asymptotic and earlier),
        f"settles {_settling(h)} vs robust_lq {_settling(lq)}, overshoot {h.overshoot_pct:.2f} %",
        f"hinf settles {_settling(h)} with {h.overshoot_pct:.2f} % overshoot; robust_lq settles "
        f"{_settling(lq)} with {lq.overshoot_pct:.2f} % overshoot",
    )


def backlash_suppressed(metrics: Mapping[str, StepMetrics], *, plant: str, case: str,
                        alpha: float) -> Verdict:
    """Claim 2 from the ``hinf`` metrics, against the half gap ``alpha``."""
    h = metrics[JUDGED]
    bound = BACKLASH_FRACTION * alpha
    holds = h.limit_cycle_pp_rad < bound and abs(h.steady_state_error_rad) < bound
    others = "; ".join(f"{name}: oscillation {m.limit_cycle_pp_rad:.3g} rad p-p, steady-state error "
                       f"{m.steady_state_error_rad:.3g} rad"
                       for name, m in metrics.items() if name != JUDGED)
    return Verdict(
        "the influence of the backlash is suppressed", JUDGED, plant, case,
        f"tail oscillation (p-p) and |steady-state error| both below {BACKLASH_FRACTION:g} alpha "
        f"= {bound:.3g} rad",
        bool(holds),
        f"oscillation {h.limit_cycle_pp_rad:.3g} rad, steady-state error {h.steady_state_error_rad:.3g} rad",
        f"hinf: tail oscillation {h.limit_cycle_pp_rad:.3g} rad p-p, drift {h.tail_drift_rad:.3g} rad, "
        f"steady-state error {h.steady_state_error_rad:.3g} rad, bound {bound:.3g} rad "
        f"({BACKLASH_FRACTION:g} alpha); {others}",
    )


def friction_work_time(t: np.ndarray, friction: np.ndarray, omega: np.ndarray,
                       share: float = WORK_SHARE) -> tuple[float, float]:
    """``(t_share, energy)``: when ``share`` of ``integral |F omega| dt`` is reached, and that integral (J).

    ``t_share`` is measured from ``t[0]``; ``0`` when the friction does no work.
    """
    power = np.abs(friction * omega)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    total = float(work[-1])
    if total <= 0.0:
        return 0.0, 0.0
    return float(t[np.searchsorted(work, share * total)] - t[0]), total


def friction_at_start(trajectories: Mapping[str, Trajectory], *, plant: str, case: str) -> Verdict:
    """Claim 3 from the ``hinf`` trajectory (the others' ``t90`` for context)."""
    traj = trajectories[JUDGED]
    end = START_FRACTION * (traj.t[-1] - traj.t[0])

    def times(tr: Trajectory) -> tuple[tuple[float, float], tuple[float, float]]:
        return (friction_work_time(tr.t, tr.friction_d, tr.omega_d),
                friction_work_time(tr.t, tr.friction_l, tr.omega_l))

    (td, wd), (tl, wl) = times(traj)
    others = "; ".join(f"{name}: drive {d[0]:.2f} s, load {l[0]:.2f} s"
                       for name, (d, l) in ((n, times(tr)) for n, tr in trajectories.items() if n != JUDGED))
    return Verdict(
        "friction occurs at start", JUDGED, plant, case,
        f"{100 * WORK_SHARE:g} % of the energy each disc's friction dissipates (integral |F omega| dt) "
        f"is dissipated in the first {100 * START_FRACTION:g} % of the run (t <= {end:.2f} s)",
        bool(td <= end and tl <= end),
        f"t90 drive {td:.2f} s, load {tl:.2f} s (limit {end:.2f} s)",
        f"hinf: {100 * WORK_SHARE:g} % of the friction work done by t = {td:.3f} s on the drive "
        f"({wd:.3g} J in all) and t = {tl:.3f} s on the load ({wl:.3g} J); {others or 'no other controller'}",
    )
