"""The paper's claims (section 4) turned into measured verdicts.

Each claim is judged on one controller, one plant and one case, from the
run's metrics and trajectories; the verdict names the controller, states the
definition it tests and gives the measured numbers.

1. *H-infinity converges to pi/2 asymptotically and earlier than robust LQ*,
   judged on ``hinf``: it approaches with an overshoot below the 2 % band
   (asymptotically) and with a smaller IAE than ``robust_lq`` (IAE first: the
   2 % settling time jumps by the whole rise when a few percent of overshoot
   leave the band; it is reported, not judged). Judged on runs at equal
   effort (the matched designs of :mod:`twin.paper.comparison`) unless the scenario
   asks for the hand-weighted ones.
2. *The influence of the backlash is suppressed*, judged on ``hinf`` at equal
   effort (:func:`backlash_sensitivity_verdict`): the plant with the backlash
   against the same plant with the backlash closed; ``hinf``'s RMS load-angle
   deviation and IAE increase caused by the backlash must both be the smallest of
   the three designs.
3. *Friction occurs at start*, judged on ``hinf``: the friction acts during
   the first part of the manoeuvre, not after it. The paper's Figure 8 shows
   the friction's transients at the start of the step; a disc at rest may go
   on *holding* a static friction torque afterwards, which does no work. So
   the measure is the energy each disc's friction dissipates,
   ``integral |F(t) omega(t)| dt``: the claim holds when, on both discs,
   ``WORK_SHARE`` (90 %) of it is dissipated within the first
   ``START_FRACTION`` (20 %) of the run. The instant that share is reached
   (``t90``) is the measured number.

A claim the runs cannot test is *not run* (``holds`` is ``None``), never
"holds": claim 2 when the backlash costs no design anything (no backlash: the runs
with and without it are the same), claim 3 when a disc's friction does no
work (no friction to occur).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from twin.runs.metrics import SETTLING_BAND, StepMetrics
from twin.runs.trajectory import Trajectory

JUDGED = "hinf"  # the paper's proposed design: the claims are about it
START_FRACTION = 0.2  # of the run: where "at the start" ends
WORK_SHARE = 0.9  # of the friction's dissipated energy: the friction has "occurred"


@dataclass(frozen=True)
class Verdict:
    """One claim judged on one controller, plant and case: the definition, the outcome, the numbers."""

    claim: str
    controller: str  # the controller judged
    plant_kind: str  # "twin" or "reduced"
    case: str
    definition: str  # what was tested, in words
    holds: bool | None  # None: not run (the runs cannot test the claim)
    measured: str  # the deciding numbers, short (the terminal's line)
    evidence: str  # every number, with the other controllers for context (the report)


def _settling(m: StepMetrics) -> str:
    return "not settled" if not m.settled else f"{m.settling_time_s:.3f} s"


def converges_earlier(metrics: Mapping[str, StepMetrics], *, plant_kind: str, case: str) -> Verdict:
    """Claim 1 from the ``hinf`` and ``robust_lq`` metrics of one plant and case (IAE first)."""
    h, lq = metrics[JUDGED], metrics["robust_lq"]
    asymptotic = h.overshoot_pct <= 100 * SETTLING_BAND
    earlier = h.iae < lq.iae
    return Verdict(
        "H-infinity converges to the reference asymptotically and earlier than robust LQ",
        JUDGED, plant_kind, case,
        f"at most {100 * SETTLING_BAND:g} % overshoot and a smaller IAE than robust_lq",
        bool(asymptotic and earlier),
        f"IAE {h.iae:.3g} vs robust_lq {lq.iae:.3g} rad s, overshoot {h.overshoot_pct:.2f} %",
        f"IAE hinf {h.iae:.4g} rad s against robust_lq {lq.iae:.4g} rad s; hinf settles {_settling(h)} with "
        f"{h.overshoot_pct:.2f} % overshoot, robust_lq {_settling(lq)} with {lq.overshoot_pct:.2f} %; "
        f"peak torque {h.peak_torque_nm:.3g} and {lq.peak_torque_nm:.3g} N m",
    )


def backlash_sensitivity_verdict(sensitivity: Mapping[str, Mapping], *, plant_kind: str, case: str) -> Verdict:
    """Claim 2 measured: the backlash's cost to ``hinf`` against the other designs at equal effort.

    ``sensitivity`` maps each design to its ``backlash`` entry
    (:meth:`twin.paper.comparison.front.BacklashSensitivity.to_dict`: the plant with
    the backlash against the same plant with the backlash closed). Holds when ``hinf``'s
    RMS load-angle deviation caused by the backlash and its IAE increase are both
    the smallest of the designs.
    """
    h = sensitivity[JUDGED]
    others = {n: b for n, b in sensitivity.items() if n != JUDGED}
    holds = all(h["rms_deviation_rad"] <= b["rms_deviation_rad"] and h["iae_increase"] <= b["iae_increase"]
                for b in others.values())
    tested = any(b["max_deviation_rad"] > 0 for b in sensitivity.values())  # the backlash changes some run
    return Verdict(
        "the influence of the backlash is suppressed", JUDGED, plant_kind, case,
        "the backlash's cost (the plant with the backlash against it closed), RMS load-angle deviation and IAE "
        "increase, the smallest of the three designs",
        bool(holds) if tested else None,
        ("" if tested else "not run: the backlash changes no run; ")
        + f"RMS deviation {h['rms_deviation_rad']:.3g} rad, IAE {h['iae_increase_pct']:+.2f} %",
        "; ".join(f"{n}: RMS deviation {b['rms_deviation_rad']:.3g} rad, IAE {b['iae_increase_pct']:+.2f} %"
                  for n, b in sensitivity.items()),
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


def friction_at_start(trajectories: Mapping[str, Trajectory], *, plant_kind: str, case: str) -> Verdict:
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
        "friction occurs at start", JUDGED, plant_kind, case,
        f"{100 * WORK_SHARE:g} % of the energy each disc's friction dissipates (integral |F omega| dt) "
        f"is dissipated in the first {100 * START_FRACTION:g} % of the run (t <= {end:.2f} s)",
        bool(td <= end and tl <= end) if wd > 0 and wl > 0 else None,
        ("" if wd > 0 and wl > 0 else f"not run: the friction does no work (drive {wd:.3g} J, load {wl:.3g} J); ")
        + f"t90 drive {td:.2f} s, load {tl:.2f} s (limit {end:.2f} s)",
        f"hinf: {100 * WORK_SHARE:g} % of the friction work done by t = {td:.3f} s on the drive "
        f"({wd:.3g} J in all) and t = {tl:.3f} s on the load ({wl:.3g} J); {others or 'no other controller'}",
    )
