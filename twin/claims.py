"""The paper's claims (section 4) turned into measured verdicts.

Each claim is checked on one plant at one case from the run's metrics and
trajectories; the verdict says whether it holds and gives the numbers.

1. *H-infinity converges to pi/2 asymptotically and earlier than robust LQ*:
   ``hinf`` approaches with an overshoot below the 2 % band (asymptotically)
   and with a smaller IAE than ``robust_lq`` (IAE first: the settling time
   jumps with a few percent of overshoot). Judged on runs at equal effort
   (the matched designs of :mod:`twin.comparison`) unless the scenario asks
   for the hand-weighted ones.
2. *The influence of the backlash is suppressed*: measured at equal effort
   (:func:`backlash_sensitivity_verdict`): the twin with the gap against the
   same twin with the gap closed; ``hinf``'s RMS load-angle deviation and IAE
   increase caused by the gap must be the smallest of the three designs.
3. *Friction occurs at the start*: on both discs the friction torque first
   reaches ``ONSET_LEVEL`` of its largest magnitude within the first
   ``START_FRACTION`` of the run (the breakaway when the step sets the discs
   moving; a disc at rest afterwards may go on holding its static friction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from twin.metrics import SETTLING_BAND, StepMetrics
from twin.trajectory import Trajectory

START_FRACTION = 0.2  # of the run: where "at the start" ends
ONSET_LEVEL = 0.9  # of the largest |friction|: the friction has "occurred"


@dataclass(frozen=True)
class Verdict:
    """One claim on one plant and case: holds or not, and the measured evidence."""

    claim: str
    plant: str
    case: str
    holds: bool
    evidence: str


def converges_earlier(metrics: Mapping[str, StepMetrics], *, plant: str, case: str) -> Verdict:
    """Claim 1 from the ``hinf`` and ``robust_lq`` metrics of one plant and case.

    IAE first: ``hinf`` approaches asymptotically (overshoot within the 2 %
    band) and its IAE is below ``robust_lq``'s. The 2 % settling time is
    reported, not judged: it jumps by the whole rise time when a few percent
    of overshoot leave the band.
    """
    h, lq = metrics["hinf"], metrics["robust_lq"]
    asymptotic = h.overshoot_pct <= 100 * SETTLING_BAND
    earlier = h.iae < lq.iae
    fmt = lambda m: "not settled" if not m.settled else f"{m.settling_time_s:.3f} s"  # noqa: E731
    return Verdict(
        "H-infinity converges to the reference asymptotically and earlier than robust LQ",
        plant, case, bool(asymptotic and earlier),
        f"IAE hinf {h.iae:.4g} rad s against robust_lq {lq.iae:.4g} rad s; hinf settles {fmt(h)} with "
        f"{h.overshoot_pct:.2f} % overshoot, robust_lq {fmt(lq)} with {lq.overshoot_pct:.2f} %; "
        f"peak torque {h.peak_torque_nm:.3g} and {lq.peak_torque_nm:.3g} N m",
    )


def friction_at_start(trajectory: Trajectory, *, plant: str, case: str) -> Verdict:
    """Claim 3 from the ``hinf`` trajectory: both frictions set in early in the run."""
    t = trajectory.t
    end = t[0] + START_FRACTION * (t[-1] - t[0])
    parts = []
    holds = True
    for name, f in (("drive", trajectory.friction_d), ("load", trajectory.friction_l)):
        magnitude = np.abs(f)
        peak = float(magnitude.max())
        onset = float(t[np.argmax(magnitude >= ONSET_LEVEL * peak)]) if peak > 0 else float("inf")
        holds &= bool(onset <= end)
        parts.append(f"{name} friction reaches {ONSET_LEVEL:g} of its peak {peak:.3g} N m "
                     f"at t = {onset:.3f} s (start: t <= {end:.2f} s)")
    return Verdict("friction occurs at the start", plant, case, holds, "; ".join(parts))


def backlash_sensitivity_verdict(sensitivity: Mapping[str, Mapping], *, case: str) -> Verdict:
    """Claim 2 measured: the backlash's cost to ``hinf`` against the other designs at equal effort.

    ``sensitivity`` maps each design to its ``backlash`` entry of
    ``comparison.json`` (the twin with the gap against the twin with the gap
    closed). Holds when ``hinf``'s RMS load-angle deviation caused by the gap
    and its IAE increase are both the smallest of the designs.
    """
    h = sensitivity["hinf"]
    others = {n: b for n, b in sensitivity.items() if n != "hinf"}
    holds = all(h["rms_deviation_rad"] <= b["rms_deviation_rad"] and h["iae_increase"] <= b["iae_increase"]
                for b in others.values())
    text = "; ".join(f"{n}: RMS deviation {b['rms_deviation_rad']:.3g} rad, IAE +{b['iae_increase_pct']:.2f} %"
                     for n, b in sensitivity.items())
    return Verdict("the influence of the backlash is suppressed (least backlash cost at equal effort)",
                   "twin", case, bool(holds), text)
