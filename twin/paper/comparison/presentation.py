"""The comparison presented: the front figure, the report's "Fair comparison" section, a terminal summary.

Everything here reads the ``comparison.json`` document
(:meth:`~twin.paper.comparison.study.Comparison.to_dict`), so a run folder can be
presented again without re-running anything.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import matplotlib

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


def front_png(doc: Mapping) -> bytes:
    """IAE against peak torque, one curve per design, at the paper's case and the worst vertex.

    Certified points are filled, uncertified ones open, the matched point a
    star; the budget is a vertical line, the torque limit a dotted one.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True)
    names = list(doc["fronts"])
    for ax, where in zip(axes, WHERE):
        for i, name in enumerate(names):
            colour = controller_colour(name, i)
            pts = [(p["metrics"][where]["peak_torque_nm"], p["metrics"][where]["iae"], p)
                   for p in doc["fronts"][name] if p["metrics"][where] is not None]
            if not pts:
                continue
            label = name if where == "paper_case" else f"{name} ({doc['designs'][name]['worst_vertex']})"
            ax.plot([x for x, _, _ in pts], [y for _, y, _ in pts], "-", color=colour, linewidth=1.2, label=label)
            for x, y, p in pts:
                if p["matched"]:
                    ax.plot(x, y, "*", color=colour, markersize=13, markeredgecolor="black", zorder=5)
                else:
                    ax.plot(x, y, "o", color=colour, markersize=6,
                            markerfacecolor=colour if p["certified"] else "white", zorder=4)
        ax.axvline(doc["budget_nm"], color="black", linestyle="--", linewidth=1.0)
        ax.axvline(doc["torque_limit_nm"], color="grey", linestyle=":", linewidth=1.0)
        ax.set_xlabel("effort: peak torque on the twin, exact angles (N m)")
        ax.set_title(f"twin at the {WHERE[where]}")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("IAE (rad s)")
    fig.suptitle(f"Trade-off fronts: W_e swept, budget {doc['budget_nm']:.3g} N m (dashed), "
                 f"limit (dotted); star: matched, open: not certified", fontsize=10)
    return png_bytes(fig)


def matched_table(doc: Mapping) -> list[str]:
    """Per design: matched W_e, effort, metrics at both cases, backlash cost, certificates."""
    rows = []
    for name, d in doc["designs"].items():
        pc, wv, b, c = d["metrics"]["paper_case"], d["metrics"]["worst_vertex"], d["backlash"], d["certificate"]
        rows.append((name, d["W_e"], d["twin_peak_torque_nm"], pc["iae"], pc["settling_time_s"], pc["overshoot_pct"],
                     pc["steady_state_error_rad"], pc["peak_torque_nm"], f"{d['worst_vertex']}: {_fmt(wv['iae'])}",
                     b["iae_increase_pct"], b["rms_deviation_rad"], c["status"],
                     "yes" if c["relies_on_friction"] else "no", c["lyapunov_condition"]))
    return markdown_table(("design", "W_e", "effort (N m)", "IAE (rad s)", "settling (s)", "overshoot (%)",
                           "steady-state error (rad)", "peak torque, counts (N m)", "worst vertex: IAE",
                           "backlash: IAE +%", "backlash: RMS dev. (rad)", "certificates",
                           "relies on friction", "cond(X)"), rows, fmt=_fmt)


def front_table(doc: Mapping) -> list[str]:
    """Every front point with its status and metrics at both cases."""
    rows = []
    for name, points in doc["fronts"].items():
        for p in points:
            pc, wv = p["metrics"]["paper_case"], p["metrics"]["worst_vertex"]
            get = (lambda m, k: None if m is None else m[k])  # noqa: E731
            rows.append((name, p["W_e"], "matched" if p["matched"] else "", p["status"],
                         get(pc, "peak_torque_nm"), get(pc, "iae"), get(pc, "settling_time_s"),
                         get(pc, "overshoot_pct"), get(pc, "steady_state_error_rad"),
                         get(wv, "peak_torque_nm"), get(wv, "iae"), get(wv, "settling_time_s"),
                         get(wv, "overshoot_pct"), get(wv, "steady_state_error_rad"),
                         "" if p["reason"] is None else p["reason"]))
    return markdown_table(("design", "W_e", "", "status", "peak (N m)", "IAE", "settling (s)", "overshoot (%)",
                           "sse (rad)", "worst: peak", "worst: IAE", "worst: settling", "worst: overshoot",
                           "worst: sse", "why not certified"), rows, fmt=_fmt)


def tightness_table(doc: Mapping) -> list[str]:
    """Per design: the certified bound, the true worst case on the vertices and the dense grid, their ratio."""
    rows = []
    for name, d in doc["designs"].items():
        r = d.get("synthesis")
        if r is None:
            continue
        rows.append((name, f"{r['lyapunov']}{', refined' if r['refined'] else ''}", r["objective"],
                     r["lmi_bound"], r["lmi_true_worst_case"], r["certified_bound"], r["true_worst_case"],
                     r["tightness"], r["points"]))
    return markdown_table(("design", "synthesis", "objective", "LMI bound", "LMI gain: true worst case",
                           "certified bound", "true worst case", "bound / worst", "points"), rows, fmt=_fmt)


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


def fair_comparison_section(doc: Mapping, *, figure: str) -> list[str]:
    """The report's "Fair comparison" section (a ``##`` heading and its body)."""
    fam = doc["family"]
    lines = [
        "## Fair comparison",
        "",
        f"Each design is the member of a one-parameter family (`W_e` free; `W_x` = {fam['W_x']} on "
        f"`theta_d, theta_l, omega_d, omega_l`, `hinf` adds {fam['W_x_friction']} on `z_d, z_l`; "
        f"`W_u` = {fam['W_u']:g}; each design's own pole region{_hinf_law(fam)}) whose effort, the {fam['effort']}, is "
        f"{doc['budget_nm']:.3g} N m ({doc['budget_fraction']:g} of the {doc['torque_limit_nm']:g} N m limit): "
        f"`W_e` found by a bracketed root search on the nonlinear reduced model and confirmed on the twin. "
        f"Metrics below are on the twin with every effect on (encoder counts included, so the peak torque "
        f"carries the counts' velocity spikes), at the paper's case `{doc['paper_case']}` and at each "
        f"design's worst vertex (largest IAE). Backlash: the same twin with the gap closed.",
        "",
        *matched_table(doc),
        "",
        f"![Trade-off fronts]({figure})",
        "",
        "Certificates: the design model's (poles, region, bound, sampled loop, linear step) and the loop that "
        "runs (the runtime law's velocity estimate, bristle observer and integrator, linearized at rest and "
        "at the manoeuvre's speed, with and without a one-sample delay and the friction, on the dense grid; "
        "controllers.json). A point that fails either is shown as uncertified with the first failure.",
        "",
        *front_table(doc),
        "",
        "Tightness: each design's certified bound against the true worst case of its own objective (the "
        "H-infinity norm of its performance channel, or its LQ cost) over its vertices and the loop "
        "certificate's dense grid (controllers.json `synthesis`).",
        "",
        *tightness_table(doc),
        "",
        "Each design on every design's objective (true worst case over that design's points; a gain maps "
        "onto the objective's states by name, a state it does not feed back gets 0):",
        "",
        *cross_objective_table(doc),
        "",
    ]
    return lines


def compare_summary(doc: Mapping, *, folder, seconds: float):
    """The terminal summary of ``belt-twin compare`` (:mod:`twin.presentation.summary`): verdicts, the matched designs, files."""
    from twin.presentation.summary import FileEntry, MetricTable, Summary, VerdictLine, cell

    rows = []
    for name, d in doc["designs"].items():
        pc, b, c = d["metrics"]["paper_case"], d["backlash"], d["certificate"]
        rows.append((name, cell(d["W_e"], 4), cell(d["twin_peak_torque_nm"]), cell(pc["iae"]),
                     cell(pc["settling_time_s"]), cell(pc["overshoot_pct"]), f"+{b['iae_increase_pct']:.1f} %",
                     c["status"] + (", relies on friction" if c["relies_on_friction"] else "")))
    table = MetricTable(title=f"Matched designs: effort {doc['budget_nm']:.3g} N m on the twin at {doc['paper_case']}",
                        header=("design", "W_e", "effort (N m)", "IAE (rad s)", "settling (s)", "overshoot (%)",
                                "backlash IAE", "certificates"), rows=tuple(rows))
    verdicts = tuple(VerdictLine(holds=v["holds"], subject=v["controller"], text=f"{v['claim']}: {v['measured']}")
                     for v in doc["verdicts"])
    files = (FileEntry("report.md", "the fair comparison: tables, front figure"),
             FileEntry("comparison.json", "budget, matched weights, metrics, backlash cost, certificates, fronts"),
             FileEntry("controllers.json", "the matched designs (--design reads them)"),
             FileEntry("figures", "front_iae_torque.png: IAE against effort"),
             FileEntry("trajectories", "the matched designs on the twin at every case"),
             FileEntry("metrics.json", "their step metrics"),
             FileEntry("scenario.toml", "every parameter: --scenario gives the same numbers"))
    return Summary(command="compare", headline=f"3 designs matched and swept in {seconds:.1f} s", folder=folder,
                   verdicts=verdicts, table=table, files=files,
                   next_steps=(f"belt-twin simulate --controller robust_lq --plant twin --case {doc['paper_case']} "
                               f"--design {folder}/controllers.json",))
