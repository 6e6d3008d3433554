"""The paper's claims on runs that cannot test them: "not run", never "holds"."""

from __future__ import annotations

import numpy as np

from twin.paper.claims import START_FRACTION, backlash_sensitivity_verdict, friction_at_start
from twin.paper.reproduce import verdict_line
from twin.presentation.summary import NOT_RUN
from twin.runs.trajectory import Trajectory

T = np.linspace(0.0, 1.0, 1001)


def _run(friction: float) -> Trajectory:
    """A step whose discs move in the first 10 % of the run, against ``friction`` N m there."""
    moving = (T < 0.1).astype(float)
    zero = 0.0 * T
    return Trajectory(t=T, ref=zero + 1.0, theta_d=zero, theta_l=zero, omega_d=moving, omega_l=moving, tau=zero,
                      backlash_angle=zero, friction_d=friction * moving, friction_l=friction * moving)


def test_friction_that_does_no_work_is_not_run():
    runs = {"hinf": _run(0.0), "robust_lq": _run(0.0)}
    v = friction_at_start(runs, plant_kind="reduced", case="vertex1")
    assert v.holds is None and v.measured.startswith("not run: the friction does no work")
    assert verdict_line(v).holds == NOT_RUN
    # the bite: the same runs with friction working in the first 10 % (< 20 %) hold
    assert 0.1 < START_FRACTION
    assert friction_at_start({"hinf": _run(0.01), "robust_lq": _run(0.01)}, plant_kind="reduced",
                             case="vertex1").holds is True


def test_a_gap_that_changes_no_run_is_not_run():
    none = {"rms_deviation_rad": 0.0, "max_deviation_rad": 0.0, "iae_increase": 0.0, "iae_increase_pct": 0.0}
    v = backlash_sensitivity_verdict({n: none for n in ("hinf", "hinf_backlash", "robust_lq")},
                                     plant_kind="twin", case="vertex1")
    assert v.holds is None and v.measured.startswith("not run")
    some = {**none, "rms_deviation_rad": 1e-3, "max_deviation_rad": 2e-3, "iae_increase": 1e-3}
    assert backlash_sensitivity_verdict({"hinf": none, "hinf_backlash": some, "robust_lq": some},
                                        plant_kind="twin", case="vertex1").holds is True


def test_an_iae_decrease_is_printed_with_its_own_sign():
    """A closed gap that costs IAE reads ``-0.10 %``, never ``+-0.10 %``."""
    base = {"rms_deviation_rad": 1e-3, "max_deviation_rad": 2e-3, "iae_increase": -1e-3}
    v = backlash_sensitivity_verdict({"hinf": {**base, "iae_increase_pct": -0.1},
                                      "hinf_backlash": {**base, "iae_increase": 1e-3, "iae_increase_pct": 0.25},
                                      "robust_lq": {**base, "iae_increase": 1e-3, "iae_increase_pct": 0.0}},
                                     plant_kind="twin", case="vertex1")
    assert v.measured.endswith("IAE -0.10 %") and "+-" not in v.evidence
    assert "hinf_backlash: RMS deviation 0.001 rad, IAE +0.25 %" in v.evidence and "IAE +0.00 %" in v.evidence
