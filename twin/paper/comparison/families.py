"""Both synthesis families at equal effort: the paper's LMI gains beside the refined ones, and their sampled loops.

With ``[comparison] synthesis = "refined"`` (default) the comparison judges
the refined family; the paper's common-``X`` LMI family is matched to the same
budget as well (:func:`lmi_settings`: the same settings, ``synthesis =
"lmi"``), so that the report shows, per design, both gains at equal effort:
``W_e``, the twin's peak and the step metrics of the matching's accepted twin
run at the paper's case (exact angles), the certified bound and the true worst
case. Claim 1 is judged on the LMI family too, for comparison only: the
verdicts are the refined family's.

:func:`sampled_norms` puts beside each H-infinity design the true worst case of
its performance channel in the sampled loop (:mod:`controllers.sampled_norm`),
without and with a one-sample delay, beside the continuous-time design model's
(what the LMI bound is about; the refinement minimizes the sampled loop's by
default, ``objective_loop``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from controllers.design import Design
from controllers.sampled_norm import sampled_worst_case
from twin.paper.claims import converges_earlier
from twin.paper.comparison.matching import MatchedDesign
from twin.scenario import Scenario


def lmi_settings(scenario: Scenario) -> Scenario | None:
    """``scenario`` with the LMI family (``synthesis = "lmi"``); ``None`` if it already compares that family."""
    if scenario.comparison.synthesis == "lmi":
        return None
    return dataclasses.replace(scenario, comparison=dataclasses.replace(scenario.comparison, synthesis="lmi"))


def sampled_norms(design: Design, dense: Sequence) -> dict | None:
    """The performance channel's worst case over the design's points: continuous, sampled without and with a
    one-sample delay (``None`` for the LQ design: its objective is a cost)."""
    r = design.synthesis_record
    if design.bound_name != "gamma" or r is None:
        return None
    no_delay, delayed = sampled_worst_case([*design.vertices, *dense], design.output, design.K,
                                           design.sample_time, (0, 1))
    return {"continuous": r.worst, "sampled_no_delay": no_delay, "sampled_one_sample_delay": delayed,
            "sampled_over_continuous": no_delay / r.worst}


def family_entry(m: MatchedDesign, dense: Sequence) -> dict:
    """One design of the LMI family at equal effort, for ``comparison.json``."""
    r = m.design.synthesis_record
    return {"W_e": m.W_e, "twin_peak_torque_nm": m.twin_peak, "reduced_peak_torque_nm": m.reduced_peak,
            "tuning": [e.to_dict() for e in m.evaluations],
            "metrics_paper_case": m.twin_metrics.to_dict(),
            "synthesis": None if r is None else r.to_dict(),
            "sampled_loop": sampled_norms(m.design, dense)}


def lmi_family(matched: Mapping[str, MatchedDesign], dense: Mapping[str, Sequence], paper_case: str) -> dict:
    """The ``comparison.json`` section of the LMI family: every design, and claim 1 judged on it (for comparison)."""
    v = converges_earlier({n: m.twin_metrics for n, m in matched.items()}, plant_kind="twin", case=paper_case)
    return {"synthesis": "lmi",
            "designs": {n: family_entry(m, dense[n]) for n, m in matched.items()},
            "claim_1": {"holds": v.holds, "measured": v.measured,
                        "note": "for comparison only: the verdicts are the refined family's"}}
