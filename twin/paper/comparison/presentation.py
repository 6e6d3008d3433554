"""The comparison presented: the front figure, the report's "Fair comparison" section, a terminal summary.

Everything here reads the ``comparison.json`` document
(:meth:`~twin.paper.comparison.study.Comparison.to_dict`), so a run folder can be
presented again without re-running anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import matplotlib

from twin.paper.comparison.baseline import baseline_section
from twin.paper.headline import FAMILIES_MARKERS, MARGINS_MARKERS, MATCHED_MARKERS  # the docs quote these tables
from twin.paper.report import MARGIN_HEADER, margin_cells, margins_table
from twin.presentation.palette import controller_colour
from twin.presentation.png import png_bytes
from twin.presentation.tables import markdown_table

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FRONT_FIGURE = "front_iae_torque.png"
WHERE = {"paper_case": "paper's case", "worst_vertex": "worst vertex"}


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _saturation_label(doc: Mapping, name: str, where: str) -> str:
    W = doc["designs"][name]["saturates_from_W_e"][where]
    return "" if W is None else f", saturates from W_e {W:.3g}"


def front_png(doc: Mapping) -> bytes:
    """IAE against peak torque, one curve per design, at the paper's case and the worst vertex.

    Certified points are filled, uncertified ones open, the matched point a
    star; a saturated point (its run reached the torque limit: its peak
    measures no effort) is a cross on the limit, joined to the rest by a dashed
    segment where saturation begins (each legend names the ``W_e`` it begins at);
    the budget is a vertical dashed line, the limit a dotted one with the
    saturated band shaded beyond it.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
    names = list(doc["fronts"])
    limit = doc["torque_limit_nm"]
    for ax, where in zip(axes, WHERE):
        for i, name in enumerate(names):
            colour = controller_colour(name, i)
            pts = [(p["metrics"][where]["peak_torque_nm"], p["metrics"][where]["iae"], p)
                   for p in doc["fronts"][name] if p["metrics"][where] is not None]
            if not pts:
                continue
            label = name if where == "paper_case" else f"{name} ({doc['designs'][name]['worst_vertex']})"
            free = [(x, y) for x, y, p in pts if not p["saturated"][where]]
            sat = [(x, y) for x, y, p in pts if p["saturated"][where]]
            ax.plot([x for x, _ in free], [y for _, y in free], "-", color=colour, linewidth=1.2,
                    label=label + _saturation_label(doc, name, where))
            if free and sat:  # where saturation begins
                ax.plot([free[-1][0], sat[0][0]], [free[-1][1], sat[0][1]], "--", color=colour, linewidth=1.0)
            for x, y, p in pts:
                if p["saturated"][where]:
                    ax.plot(x, y, "X", color=colour, markersize=13, markeredgecolor="black", zorder=5)
                if p["matched"]:
                    ax.plot(x, y, "*", color=colour, markersize=11 if p["saturated"][where] else 13,
                            markeredgecolor="black", zorder=6)
                elif not p["saturated"][where]:
                    ax.plot(x, y, "o", color=colour, markersize=6,
                            markerfacecolor=colour if p["certified"] else "white", zorder=4)
        ax.axvline(doc["budget_nm"], color="black", linestyle="--", linewidth=1.0)
        ax.axvline(limit, color="grey", linestyle=":", linewidth=1.0)
        ax.axvspan(limit, limit * 1.03, color="red", alpha=0.12, label="saturated: at the limit, no effort measured")
        ax.set_xlabel("effort: peak torque on the twin, exact angles (N m)")
        title = f"twin at the {WHERE[where]}"
        if where == "worst_vertex":
            title += f": {doc['worst_vertex_comparison']}"
        ax.set_title(title)
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("IAE (rad s)")
    fig.suptitle(f"Trade-off fronts: W_e swept, budget {doc['budget_nm']:.3g} N m (dashed), limit (dotted); "
                 f"star: matched, open: not certified, cross: saturated", fontsize=10)
    return png_bytes(fig)


def matched_table(doc: Mapping) -> list[str]:
    """Per design: matched W_e, effort (both runs), metrics of the effort runs at both cases (the margins beside
    IAE), backlash, certificates."""
    rows = []
    for name, d in doc["designs"].items():
        pc, wv, b, c = d["metrics"]["paper_case"], d["metrics"]["worst_vertex"], d["backlash_sensitivity"], d["certificate"]
        exact, counts = d["effort"]["paper_case"]["exact_angles"], d["effort"]["paper_case"]["encoder_counts"]
        sat = lambda e: " (saturated)" if e["saturated"] else ""  # noqa: E731
        rows.append((name, d["W_e"], f"{_fmt(exact['peak_torque_nm'])}{sat(exact)}",
                     f"{_fmt(counts['peak_torque_nm'])}{sat(counts)}", exact["torque_energy_n2m2s"],
                     counts["torque_energy_n2m2s"], pc["iae"], *margin_cells(c.get("margins")),
                     pc["settling_time_s"], pc["overshoot_pct"],
                     pc["steady_state_error_rad"], f"{d['worst_vertex']}: {_fmt(wv['iae'])}",
                     b["iae_increase_pct"], b["rms_deviation_rad"], c["status"],
                     "yes" if c["relies_on_friction"] else "no", c["lyapunov_condition"]))
    return markdown_table(("design", "W_e", "peak, exact angles (N m)", "peak, encoder counts (N m)",
                           "energy, exact (N^2 m^2 s)", "energy, counts (N^2 m^2 s)", "IAE (rad s)",
                           *MARGIN_HEADER, "settling (s)", "overshoot (%)", "steady-state error (rad)",
                           "worst vertex: IAE", "backlash: IAE +%", "backlash: RMS dev. (rad)", "certificates",
                           "relies on friction", "cond(X)"), rows, fmt=_fmt)


def front_table(doc: Mapping) -> list[str]:
    """Every front point with its status and metrics at both cases."""
    rows = []
    for name, points in doc["fronts"].items():
        for p in points:
            pc, wv = p["metrics"]["paper_case"], p["metrics"]["worst_vertex"]
            get = (lambda m, k: None if m is None else m[k])  # noqa: E731
            sat = p["saturated"]
            rows.append((name, p["W_e"], "matched" if p["matched"] else "", p["status"],
                         {True: "saturated", False: "", None: "—"}[sat["paper_case"]],
                         get(pc, "peak_torque_nm"), get(pc, "iae"), get(pc, "settling_time_s"),
                         get(pc, "overshoot_pct"), get(pc, "steady_state_error_rad"),
                         {True: "saturated", False: "", None: "—"}[sat["worst_vertex"]],
                         get(wv, "peak_torque_nm"), get(wv, "iae"), get(wv, "settling_time_s"),
                         get(wv, "overshoot_pct"), get(wv, "steady_state_error_rad"),
                         "" if p["reason"] is None else p["reason"]))
    return markdown_table(("design", "W_e", "", "status", "at the limit", "peak (N m)", "IAE", "settling (s)",
                           "overshoot (%)", "sse (rad)", "worst: at the limit", "worst: peak", "worst: IAE",
                           "worst: settling", "worst: overshoot", "worst: sse", "why not certified"), rows, fmt=_fmt)


def tightness_table(doc: Mapping) -> list[str]:
    """Per design: the certified bound, the true worst case on the vertices and the dense grid, their ratio."""
    rows = []
    for name, d in doc["designs"].items():
        r, s = d.get("synthesis"), d.get("sampled_loop") or {}
        if r is None:
            continue
        rows.append((name, f"{r['lyapunov']}{', refined' if r['refined'] else ''}",
                     f"{r['objective']}, {r['objective_loop']} loop", r["objective_worst_case"],
                     r["lmi_bound"], r["lmi_true_worst_case"], r["certified_bound"], r["true_worst_case"],
                     r["tightness"], s.get("sampled_no_delay"), s.get("sampled_one_sample_delay"), r["points"]))
    return markdown_table(("design", "synthesis", "objective", "objective: true worst case", "LMI bound",
                           "LMI gain: true worst case (continuous)", "certified bound",
                           "true worst case (continuous)", "bound / worst", "sampled loop: worst case",
                           "sampled, one-sample delay: worst case", "points"), rows, fmt=_fmt)


def families_table(doc: Mapping) -> list[str]:
    """Per design, both families at equal effort: the paper's LMI gain and the refined one (twin, paper's case)."""
    lmi = doc.get("lmi_family")
    if lmi is None:
        return []
    rows = []
    for name, d in ((n, d) for n, d in doc["designs"].items() if n in lmi["designs"]):
        for label, e, m in (("LMI (common X)", lmi["designs"][name], lmi["designs"][name]["metrics_paper_case"]),
                            ("refined (judged)", d, d["metrics"]["paper_case"])):
            r, s = e["synthesis"] or {}, e["sampled_loop"] or {}
            rows.append((name, label, e["W_e"], e["twin_peak_torque_nm"], m["iae"], m["settling_time_s"],
                         m["overshoot_pct"], r.get("certified_bound"), r.get("true_worst_case"),
                         s.get("sampled_no_delay")))
    return markdown_table(("design", "synthesis", "W_e", "peak (N m)", "IAE (rad s)", "settling (s)",
                           "overshoot (%)", "certified bound", "true worst case", "sampled loop: worst case"),
                          rows, fmt=_fmt)


def cross_objective_table(doc: Mapping) -> list[str]:
    """Every design's gain (columns) on every design's objective (rows); the own gain's gap to the best."""
    cross = doc.get("cross_objectives")
    if cross is None:
        return []
    gains = list(next(iter(cross["values"].values())))
    rows = [(f"{o} objective", *(row[g] for g in gains), cross["best"][o],
             "yes" if cross["own_is_best"][o] else f"no: +{100 * cross['own_gap'][o]:.1f} %")
            for o, row in cross["values"].items()]
    return markdown_table(("objective", *(f"`{g}` gain" for g in gains), "best gain", "own gain best"),
                          rows, fmt=_fmt)


def _hinf_law(fam: Mapping) -> str:
    """How the family's ``hinf`` law is structured, in words (empty for the paper's full-state law alone)."""
    parts = []
    if not fam.get("hinf_bristle_feedback", True):
        parts.append("no feedback of its bristle estimates (`K` on `z_d, z_l` exactly 0)")
    if fam.get("hinf_friction_free_vertices", False):
        parts.append("designed on the polytope from no friction to the linearized one")
    return "; `hinf`: " + ", ".join(parts) if parts else ""


def equal_effort_verdicts(doc: Mapping) -> list[str]:
    """The comparison's verdicts, one item each (judged on the effort runs)."""
    return [f"- {v['claim']} (`{v['controller']}`, {v['plant_kind']} at {v['case']}, effort runs): "
            f"{'**holds**' if v['holds'] else '**does not hold**'}. Tested: {v['definition']} "
            f"Measured: {v['evidence']}." for v in doc["verdicts"]]


def counts_effort_note(doc: Mapping) -> str:
    """The encoder-count runs' peaks, per design, with the word: they are not at equal effort."""
    peaks = ", ".join(f"`{n}` {_fmt(e['peak_torque_nm'])} N m" + (" (saturated)" if e["saturated"] else "")
                      for n, e in ((n, d["effort"]["paper_case"]["encoder_counts"])
                                   for n, d in doc["designs"].items()))
    return (f"Their effort was matched on the twin with exact angles (`effort/`); these runs read the encoder "
            f"counts and peak at {peaks} at {doc['paper_case']} (budget {doc['budget_nm']:.3g} N m): not at equal "
            f"effort. The verdicts at equal effort are the fair comparison's, below")


def fair_comparison_section(doc: Mapping, *, figure: str, same_designs: bool = True) -> list[str]:
    """The report's "Fair comparison" section (a ``##`` heading and its body); ``same_designs``
    false: the folder's ``trajectories/`` are of other designs, the sentence on them left out."""
    fam = doc["family"]
    lines = [
        "## Fair comparison",
        "",
        f"Each design is the member of a one-parameter family (`W_e` free; `W_x` = {fam['W_x']} on "
        f"`theta_d, theta_l, omega_d, omega_l`, `hinf` adds {fam['W_x_friction']} on `z_d, z_l`; "
        f"`W_u` = {fam['W_u']:g}; each design's own pole region{_hinf_law(fam)}) whose effort, the {fam['effort']}, is "
        f"{doc['budget_nm']:.3g} N m ({doc['budget_fraction']:g} of the {doc['torque_limit_nm']:g} N m limit): "
        f"`W_e` found by a bracketed root search on the nonlinear reduced model and confirmed on the twin. "
        f"Everything below is judged on {fam['judged_on']}: at the paper's case "
        f"`{doc['paper_case']}` and at each design's worst vertex (largest IAE); backlash: the same twin "
        f"with the backlash closed. "
        + ("The same designs with encoder counts (`trajectories/`) peak higher: a one-count step is a velocity "
           "spike the law turns into a torque spike; both peaks and " if same_designs else "Both peaks and ")
        + f"the torque energy ({doc['torque_energy']}) are given. A run is saturated when "
        f"{doc['saturation']['rule']} (rtol "
        f"{doc['saturation']['rtol']:g}): its peak is the limit and measures no effort.",
        "",
        MATCHED_MARKERS.begin, "", *matched_table(doc), "", MATCHED_MARKERS.end,
        "",
        "Verdicts at equal effort:",
        "",
        *equal_effort_verdicts(doc),
        "",
        *baseline_section(doc, _fmt),
        f"![Trade-off fronts]({figure})",
        "",
        f"The worst-vertex comparison is **{doc['worst_vertex_comparison']}**: the "
        f"budget is set at the paper's case; at the worst vertex the effort runs peak at "
        + ", ".join(f"`{n}` {_fmt(d['effort']['worst_vertex']['exact_angles']['peak_torque_nm'])} N m"
                    + (" (saturated)" if d["effort"]["worst_vertex"]["exact_angles"]["saturated"] else "")
                    for n, d in doc["designs"].items()) + ".",
        "",
        "Certificates: the design model's (poles, region, bound, sampled loop, linear step) and the loop that "
        "runs (the runtime law's velocity estimate, bristle observer and integrator, linearized at rest, "
        "with and without a one-sample delay and the friction, on the dense grid; controllers.json). A point "
        "that fails either is shown as uncertified with the first failure. Margins: the smallest over the dense "
        "grid of the sampled loop that runs, broken at the plant input (python-control): the balanced disk "
        "margin as simultaneous gain and phase, the gain increase, and the extra samples of delay (with the "
        "whole samples a direct test tolerates).",
        "",
        *_margins_block(doc),
        *front_table(doc),
        "",
        "Tightness: each design's objective (the H-infinity norm of its performance channel, or its LQ cost) "
        "over its vertices and the loop certificate's dense grid, on the loop the refinement minimizes it on "
        "(`objective_loop`: by default the sampled loop that runs, state sampled at the control period and "
        "torque held), and its certified bound against the true worst case of the continuous-time design "
        "model (what the LMI bound is about; controllers.json `synthesis`). The sampled-loop columns score "
        "the performance channel in the sampled loop without and with a one-sample computation delay, by the "
        "exact discrete-time norm on the same points.",
        "",
        *tightness_table(doc),
        "",
        "Each design on every design's objective (true worst case over that design's points; a gain maps "
        "onto the objective's states by name, a state it does not feed back gets 0):",
        "",
        *cross_objective_table(doc),
        "",
        *_families_section(doc),
    ]
    return lines


def _margins_block(doc: Mapping) -> list[str]:
    """Every margin record of each matched design (the report's other tables show the smallest), each with the
    point of the box that sets it; docs/controllers.md quotes it."""
    table = margins_table({name: d["certificate"].get("margins") for name, d in doc["designs"].items()})
    if not table:
        return []
    return ["Each matched design's margins, with and without the friction, each with the point of the box "
            "where it is smallest:", "", MARGINS_MARKERS.begin, "", *table, "", MARGINS_MARKERS.end, ""]


def _families_section(doc: Mapping) -> list[str]:
    lmi = doc.get("lmi_family")
    if lmi is None:
        return []
    c = lmi["claim_1"]
    return ["Both synthesis families at equal effort (each matched to the budget on its own; the twin at the "
            "paper's case, exact angles: the matching's accepted run). The verdicts above are the refined "
            "family's; on the paper's LMI family claim 1 "
            f"{'holds' if c['holds'] else 'does not hold'} ({c['measured']}).", "",
            FAMILIES_MARKERS.begin, "", *families_table(doc), "", FAMILIES_MARKERS.end, ""]


def compare_summary(doc: Mapping, *, folder, seconds: float, designs: tuple[str, ...] = ()):
    """The terminal summary of ``belt-twin compare`` (:mod:`twin.presentation.summary`): verdicts, the matched designs, files."""
    from twin.presentation.summary import NOT_RUN, FileEntry, MetricTable, Summary, VerdictLine, cell

    rows = []
    for name, d in doc["designs"].items():
        pc, b, c = d["metrics"]["paper_case"], d["backlash_sensitivity"], d["certificate"]
        counts = d["effort"]["paper_case"]["encoder_counts"]
        rows.append((name, cell(d["W_e"], 4), cell(d["twin_peak_torque_nm"]),
                     cell(counts["peak_torque_nm"]) + (" sat." if counts["saturated"] else ""), cell(pc["iae"]),
                     cell(pc["settling_time_s"]), cell(pc["overshoot_pct"]), f"{b['iae_increase_pct']:+.1f} %",
                     c["status"] + (", relies on friction" if c["relies_on_friction"] else "")))
    table = MetricTable(title=f"Matched designs: effort {doc['budget_nm']:.3g} N m on the twin at {doc['paper_case']}",
                        header=("design", "W_e", "effort (N m)", "counts peak", "IAE (rad s)", "settling (s)",
                                "overshoot (%)", "backlash IAE", "certificates"), rows=tuple(rows))
    verdicts = tuple(VerdictLine(holds=NOT_RUN if v["holds"] is None else v["holds"], subject=v["controller"],
                                 text=f"{v['claim']}: {v['measured']}")
                     for v in doc["verdicts"])
    files = (FileEntry("report.md", "the fair comparison: tables, front figure"),
             FileEntry("comparison.json", "budget, matched weights, metrics, backlash cost, certificates, fronts"),
             FileEntry("controllers.json", "the matched designs (--design reads them)"),
             FileEntry("figures", "front_iae_torque.png: IAE against effort"),
             FileEntry("trajectories", "the matched designs on the twin at every case (encoder counts)"),
             FileEntry("effort", "the effort runs the comparison is judged on (exact angles)"),
             FileEntry("metrics.json", "their step metrics"),
             FileEntry("scenario.toml", "every parameter: --scenario gives the same numbers"))
    return Summary(command="compare", headline=f"{len(doc['designs'])} designs matched and swept in {seconds:.1f} s",
                   folder=folder, designs=designs,
                   verdicts=verdicts, table=table, files=files,
                   next_steps=(f"belt-twin simulate --controller robust_lq --plant twin --case {doc['paper_case']} "
                               f"--design {folder}/controllers.json",))
