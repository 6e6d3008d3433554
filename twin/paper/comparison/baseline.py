"""What the paper's designs buy over a baseline at equal effort (the PID of :mod:`controllers.pid`).

A baseline is a registered controller that is not one of the paper's designs
(:attr:`controllers.registry.ControllerKind.paper` false). It is matched to the
same budget, certified and drawn like every design; here each paper design's
effort-run metrics are set against each baseline's: the IAE at the paper's
case and at the design's worst vertex, as a ratio (below 1: the design tracks
better at the same peak torque), and the settling times and the backlash's IAE
cost beside them.
"""

from __future__ import annotations

from collections.abc import Mapping

from controllers.registry import controller_kind, controller_names
from twin.presentation.tables import markdown_table


def _at_budget(effort: Mapping, budget: float, acceptance: float) -> bool:
    return not effort["saturated"] and abs(effort["peak_torque_nm"] / budget - 1) <= acceptance


def over_baselines(designs: Mapping[str, Mapping], *, budget: float, acceptance: float) -> dict:
    """``{baseline: {design: {...}}}`` from ``comparison.json``'s ``designs`` (empty without a baseline).

    Each ratio at the worst vertex says whether both runs there are at the budget
    (within ``acceptance``, unsaturated): the budget is matched at the paper's case only.
    """
    known = controller_names()
    baselines = [n for n in designs if n in known and not controller_kind(n).paper]
    out = {}
    for b in baselines:
        base = designs[b]
        out[b] = {}
        for n, d in designs.items():
            if n in baselines:
                continue
            pc, wv = d["metrics"]["paper_case"], d["metrics"]["worst_vertex"]
            bpc, bwv = base["metrics"]["paper_case"], base["metrics"]["worst_vertex"]
            at = all(_at_budget(x["effort"]["worst_vertex"]["exact_angles"], budget, acceptance) for x in (d, base))
            out[b][n] = {"iae_ratio_paper_case": pc["iae"] / bpc["iae"],
                         "iae_ratio_worst_vertex": wv["iae"] / bwv["iae"],
                         "worst_vertex_at_equal_effort": at,
                         "settling_time_s": pc["settling_time_s"], "baseline_settling_time_s": bpc["settling_time_s"],
                         "backlash_iae_increase_pct": d["backlash_sensitivity"]["iae_increase_pct"],
                         "baseline_backlash_iae_increase_pct": base["backlash_sensitivity"]["iae_increase_pct"]}
    return out


def baseline_section(doc: Mapping, fmt) -> list[str]:
    """The report's lines on the baselines (none without one)."""
    lines = []
    for b, rows in (doc.get("over_baselines") or {}).items():
        what = f" ({controller_kind(b).description})" if b in controller_names() else ""
        lines += [f"Over the baseline `{b}`{what} at the same effort: each design's IAE "
                  f"over `{b}`'s (below 1: better tracking at the same peak torque), on the effort runs:", "",
                  *markdown_table(("design", f"IAE / {b} IAE, paper's case", f"IAE / {b} IAE, worst vertex",
                                   "settling (s)", f"{b} settling (s)", "backlash: IAE +%", f"{b} backlash: IAE +%"),
                                  [(n, r["iae_ratio_paper_case"], f"{fmt(r['iae_ratio_worst_vertex'])}" + (
                                      "" if r["worst_vertex_at_equal_effort"] else " (not at equal effort)"),
                                    r["settling_time_s"],
                                    r["baseline_settling_time_s"], r["backlash_iae_increase_pct"],
                                    r["baseline_backlash_iae_increase_pct"]) for n, r in rows.items()], fmt=fmt), ""]
    return lines
