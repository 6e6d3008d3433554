"""How far a step's runs are from the reference: the pointwise load-angle error in rad and
encoder counts, the changes of the step metrics, and when a quantized run parts from its reference.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from twin.engine.batch import BatchRun
from twin.validation.outcome import judge

#: Metric agreement of the quantized runs (the issue's tolerances).
IAE_REL_TOL, SETTLING_TOL_S = 0.005, 2e-3


def pointwise(runs: Sequence[BatchRun], reference: Sequence[BatchRun], resolution: float) -> dict:
    """Max and RMS load-angle difference over every run (rad, counts) and where the max is."""
    diffs = [np.abs(r.theta_l - f.theta_l) for r, f in zip(runs, reference)]
    if any(not np.all(np.isfinite(d)) for d in diffs):
        return {"diverged": True}
    worst = int(np.argmax([d.max() for d in diffs]))
    k = int(np.argmax(diffs[worst]))
    all_d = np.concatenate(diffs)
    mx, rms = float(all_d.max()), float(np.sqrt(np.mean(all_d**2)))
    return {"diverged": False, "max_rad": mx, "rms_rad": rms, "max_counts": mx / resolution,
            "rms_counts": rms / resolution, "max_at": {"run": runs[worst].label, "t": float(runs[worst].t[k])}}


def _metrics(run: BatchRun, r: float):
    return judge(run, reference=r).metrics


def metric_changes(runs: Sequence[BatchRun], reference: Sequence[BatchRun], *, r: float,
                   resolution: float) -> dict:
    """Largest changes of settling time, IAE, steady-state error and final angle; agreement per the tolerances."""
    settle, iae, sse, final, agree, unmatched = 0.0, 0.0, 0.0, 0.0, True, 0
    for run, ref in zip(runs, reference):
        a, b = _metrics(run, r), _metrics(ref, r)
        if a is None or b is None:
            return {"diverged": True}
        if (a.settling_time_s is None) != (b.settling_time_s is None):
            unmatched += 1
            agree = False
        elif a.settling_time_s is not None:
            settle = max(settle, abs(a.settling_time_s - b.settling_time_s))
        iae = max(iae, abs(a.iae - b.iae) / abs(b.iae))
        sse = max(sse, abs(a.steady_state_error_rad - b.steady_state_error_rad))
        final = max(final, abs(float(run.theta_l[-1] - ref.theta_l[-1])))
    agree = agree and settle <= SETTLING_TOL_S and iae <= IAE_REL_TOL and sse <= resolution and final <= resolution
    return {"diverged": False, "settling_time_s": settle, "iae_rel": iae, "steady_state_error_rad": sse,
            "steady_state_error_counts": sse / resolution, "final_angle_rad": final,
            "final_angle_counts": final / resolution, "settled_mismatch": unmatched, "within_tolerances": agree}


def parting(runs: Sequence[BatchRun], reference: Sequence[BatchRun], resolution: float) -> dict:
    """When and by how much the quantized runs part from the reference's (first difference > one count)."""
    per = []
    for run, ref in zip(runs, reference):
        d = np.abs(run.theta_l - ref.theta_l)
        if not np.all(np.isfinite(d)):
            per.append({"run": run.label, "diverged": True})
            continue
        over = np.flatnonzero(d > resolution)
        k = int(np.argmax(d))
        first = float(run.t[over[0]]) if over.size else None
        before = float(d[:over[0]].max()) if over.size and over[0] > 0 else (float(d.max()) if not over.size else 0.0)
        per.append({"run": run.label, "diverged": False, "parts_at_s": first, "max_before_parting_rad": before,
                    "max_rad": float(d[k]), "max_at_s": float(run.t[k])})
    finite = [p for p in per if not p["diverged"]]
    parted = [p for p in finite if p["parts_at_s"] is not None]
    return {"runs_parted": len(parted), "runs": len(per),
            "earliest_parting_s": min((p["parts_at_s"] for p in parted), default=None),
            "largest_rad": max((p["max_rad"] for p in finite), default=None),
            "largest_counts": max((p["max_rad"] for p in finite), default=0.0) / resolution,
            "per_run": per}
