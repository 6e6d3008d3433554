"""The terminal summary of ``belt-twin validate`` (:mod:`twin.presentation.summary`): verdicts, key numbers, files."""

from __future__ import annotations

import math
from collections.abc import Mapping

from twin.presentation.summary import NOT_RUN, UNDECIDED, FileEntry, MetricTable, Summary, VerdictLine, cell
from twin.validation.mismatch_statistics import dominant_parameter
from twin.runs.folder import (CONTROLLERS_FILE, FIGURE_DIR, METRICS_FILE, REPORT_FILE, SCENARIO_FILE,
                              SESSION_FILE, TRAJECTORY_DIR)

#: The validation folder's files as the terminal summary lists them.
SUMMARY_FILES = (
    FileEntry(REPORT_FILE, "the verdicts, the budget, the Monte Carlo tables and figures"),
    FileEntry("validation.json", "the whole result (same seed, same file)"),
    FileEntry(FIGURE_DIR, "budget, Monte Carlo mismatch and samples"),
    FileEntry(TRAJECTORY_DIR, "the twin and the reduced prediction at every case"),
    FileEntry(METRICS_FILE, "step metrics of those runs"),
    FileEntry(CONTROLLERS_FILE, "the three designs"),
    FileEntry(SCENARIO_FILE, "every parameter, the thresholds included"),
    FileEntry(SESSION_FILE, "the Rerun recording"),
)


def verdict_line(v: Mapping) -> VerdictLine:
    """One threshold verdict of ``validation.json`` as a terminal line."""
    if v["holds"] is None:
        word = UNDECIDED if v.get("outcome") == UNDECIDED else NOT_RUN
        return VerdictLine(holds=word, subject=v["subject"], text=f"{v['check']}: {v['detail']}")
    value = "unbounded" if v["unbounded"] else cell(v["value"])
    relation = "<=" if v["holds"] else ">"
    return VerdictLine(holds=v["holds"], subject=v["subject"],
                       text=f"{v['check']}: {value} {relation} {v['limit']:g} ({v['detail']})")


def _median_max(dist: Mapping) -> str:
    return "-" if not dist or not dist.get("count") else f"{cell(dist['q50'])} / {cell(dist['max'])}"


def key_table(document: Mapping) -> MetricTable | None:
    """Per controller: the dominant effect and its mean RMS mismatch, the Monte Carlo outcome and mismatch."""
    budget, mc = document.get("budget"), document.get("monte_carlo")
    if budget is None or mc is None:
        return None
    rows = []
    for name in document["controllers"]:
        dominant = budget["dominant"].get(name)
        rms = budget["mean_rms_rad"].get(dominant, {}).get(name) if dominant else None
        s = mc["summary"]["controllers"][name]
        rows.append((name, dominant or "-", cell(rms if rms is None or math.isfinite(rms) else None),
                     f"{s['statuses']['ok']}/{s['samples']}" if s["samples"] else NOT_RUN,
                     _median_max(s["mismatch"].get("max_rad")), *_answer(document.get("statistics"), name)))
    stats = document.get("statistics")
    conf = f"{stats['confidence']:.0%}" if stats else "95 %"
    limit = f"{stats['threshold_rad']:g}" if stats else "threshold"
    return MetricTable(title="Key numbers", header=(
        "controller", "dominant effect", "its mean RMS mismatch (rad)", "samples ok",
        "mismatch max: median / worst (rad)", f"P(max > {limit} rad), {conf} interval",
        "q95 of max (rad)", "most influential parameter"), rows=tuple(rows))


def _answer(stats: Mapping | None, name: str) -> tuple[str, str, str]:
    """The exceedance interval, the 95 % quantile with its interval and the largest index, of ``name``'s max."""
    if stats is None:
        return NOT_RUN, NOT_RUN, NOT_RUN
    m = stats["controllers"][name]["max_rad"]
    e = m["exceedance"]
    q95 = next((q for q in m["quantiles"] if q["q"] == 0.95), None)
    quantile = "-" if q95 is None or q95["estimate"] is None else (
        f"{cell(q95['estimate'])} [{cell(q95['low']) if q95['low'] is not None else '-inf'}, "
        f"{cell(q95['high']) if q95['high'] is not None else 'unbounded'}]")
    return (f"{e['exceedances']}/{e['samples']}: [{100 * e['low']:.3g}, {100 * e['high']:.3g}] %", quantile,
            dominant_parameter(m) or "-")


def validation_summary(*, path, seconds: float, computed: int, resumed: int, document: Mapping,
                       designs=None) -> Summary:
    """The summary of a finished validation whose ``validation.json`` is ``document``;
    ``designs`` the :class:`~twin.design.design_set.DesignSet` it ran."""
    not_run = document.get("not_run") or []
    undecided = document.get("undecided") or []
    if not document["passed"]:
        verdict = "a threshold is exceeded"
    elif not_run or undecided:
        verdict = "every threshold that ran holds" + "".join(
            f", {word}: {', '.join(checks)}" for word, checks in ((NOT_RUN, not_run), (UNDECIDED, undecided)) if checks)
    else:
        verdict = "every threshold holds"
    question = document.get("question")
    if question is not None:
        verdict += (f"; the Monte Carlo stopped after {question['stopped_at']} samples, "
                    + ("every design's question decided" if question["decided"] else "not every question decided"))
    return Summary(
        command="validate",
        headline=f"{verdict} (exit code {document['exit_code']}); {seconds:.1f} s, "
                 f"{computed} results computed, {resumed} resumed",
        designs=() if designs is None else designs.lines(),
        folder=path, verdicts=tuple(verdict_line(v) for v in document["verdicts"]),
        table=key_table(document), files=SUMMARY_FILES, next_steps=(f"belt-twin review {path}",))
