"""``report.md`` of a validation run, from the ``validation.json`` document (deterministic text)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

from twin.presentation.tables import markdown_table
from twin.scenario import Scenario
from twin.validation.budget import ENTRIES
from twin.validation.mismatch_statistics import INFLUENCE_PARAMETERS, dominant_parameter
from twin.validation.sampling import SAMPLE_PARAMETERS


def _fmt(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if math.isinf(value):
            return "unbounded"
        return f"{value:.4g}"
    return str(value)


def _table(header: Iterable[str], rows: Iterable[Iterable]) -> list[str]:
    return markdown_table(header, rows, fmt=_fmt)


def _mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def _max_abs(values):
    values = [abs(v) for v in values if v is not None]
    return max(values) if values else None


def verdict_section(verdicts: Sequence[Mapping]) -> list[str]:
    rows = [(v["check"], v["subject"], math.inf if v["unbounded"] else v["value"], v["limit"], v["outcome"],
             v["detail"]) for v in verdicts]
    return _table(("check", "subject", "value", "limit", "outcome", "detail"), rows)


def consistency_section(c: Mapping) -> list[str]:
    lines = ["### Linearization (`mjd_transitionFD` against the analytic model)", "",
             *_table(("case", "A rel. error", "B2 rel. error", "belt mode rel. error"),
                     [(r["case"], r["A_rel_error"], r["B_rel_error"], r["belt_mode_rel_error"])
                      for r in c["linearization"]]),
             "", "### Closed loop (the same controller on both plants, ideal loop)", "",
             *_table(("controller", "case", "status", "max mismatch (rad)", "RMS mismatch (rad)", "note"),
                     [(p["controller"], p["case"], p["status"], p["max_mismatch_rad"], p["rms_mismatch_rad"],
                       p["twin_failure"] or p["reduced_failure"] or "") for p in c["closed_loop"]])]
    if c["problems"]:
        lines += ["", "**Consistency fails:**", ""] + [f"- {p}" for p in c["problems"]]
    return lines


def budget_section(b: Mapping, controllers: Sequence[str], figure: str | None) -> list[str]:
    lines = ["Each effect switched on alone on the twin (then all together), against the reduced "
             "linear model under the ideal loop (controller at every physics step, exact velocities, "
             "no saturation); `idler_inertia` is measured inside the backlash against the reduced "
             "model with its dead zone, `drive_belt_compliance` with the idler as a body of its own "
             "(see `twin/validation/budget.py`). *Residual*: the same mismatch with the effect off (the "
             "consistency floor); *shift*: the twin with the effect on minus the twin with it off.", ""]
    floor = b.get("integration_floor_rms_rad")
    if floor is not None:
        lines += [f"*Above the floor*: whether the entry's own change (its shift, else its mismatch) is above the "
                  f"integration floor, the physics step's own RMS load-angle error ({floor:.3g} rad, "
                  "`belt-twin convergence`); an entry at or below it is not resolved by the step.", ""]
    head = ["effect"] + [f"{c}: RMS mismatch (residual) [shift]" for c in controllers] + ["above the floor"]
    rows = []
    for e in b["entries"]:
        row = [e["name"]]
        for c in controllers:
            cells = e["results"][c].values()
            on = _mean([x["on"]["rms_rad"] if x["on"] else None for x in cells])
            off = _mean([x["residual"]["rms_rad"] if x["residual"] else None for x in cells])
            shift = _mean([x["shift"]["rms_rad"] if x["shift"] else None for x in cells])
            row.append("n/a" if on is None else f"{on:.3g} ({_fmt(off)}) [{_fmt(shift)}]")
        above = e.get("above_integration_floor", {})
        row.append(", ".join(f"{c}: " + ("n/a" if above.get(c) is None else ("yes" if above[c] else "NO"))
                             for c in controllers))
        rows.append(row)
    n_cases = len(next(iter(b["entries"][0]["results"].values()), {})) if b["entries"] else 0
    lines += [f"Mean RMS load-angle mismatch over the {n_cases} cases (rad):", "", *_table(head, rows), ""]
    lines += ["**Dominant effect**: " + "; ".join(f"{c}: `{b['dominant'][c] or 'n/a'}`" for c in controllers), ""]
    if figure:
        lines += [f"![Mismatch budget]({figure})", ""]
    for c in controllers:
        lines += [f"#### {c}", ""]
        rows = []
        for e in b["entries"]:
            cells = list(e["results"][c].values())
            ons = [x["on"] for x in cells if x["on"]]
            why = next((x["on_unavailable"] for x in cells if x["on_unavailable"]), "")
            shifts = [x["shift"] for x in cells if x["shift"]]
            rows.append((e["name"], e["reference"], _mean([g["rms_rad"] for g in ons]),
                         max((g["max_rad"] for g in ons), default=None),
                         max((g["max_rad"] for g in shifts), default=None),
                         _max_abs([g["settling_time_diff_s"] for g in ons]),
                         _max_abs([g["steady_state_error_diff_rad"] for g in ons]),
                         _max_abs([g["limit_cycle_pp_diff_rad"] for g in ons]),
                         f"{len(ons)}/{len(cells)}" + (f": {why}" if why and len(ons) < len(cells) else "")))
        lines += _table(("effect", "reference", "mean RMS (rad)", "max (rad)", "max shift (rad)", "|settling diff| (s)",
                         "|ss error diff| (rad)", "|limit cycle diff| (rad)", "cases"), rows) + [""]
    return lines


def _interval(low, high) -> str:
    return f"[{_fmt(low) if low is not None else '-inf'}, {_fmt(high) if high is not None else 'unbounded'}]"


def _two(x) -> str:
    return "—" if x is None else f"{x:.2f}"


def _percent(p) -> str:
    return "—" if p is None else f"{100 * p:.3g} %"


def statistics_section(stats: Mapping, controllers: Sequence[str]) -> list[str]:
    """The Monte Carlo's answer: exceedance probability, quantiles, influence of each drawn parameter."""
    conf = f"{stats['confidence']:.0%}"
    thr = stats["threshold_rad"]
    lines = ["### The answer, with its confidence", "",
             f"Over {stats['samples']} samples ({stats['sampling']} sampling), at {conf} confidence: "
             f"P(mismatch > {thr:g} rad) with its exact Clopper-Pearson interval, the quantiles with their "
             "distribution-free (order-statistic) intervals (*unbounded*: too few samples to bound that side); "
             "both assume independent, identically distributed samples. A sample without a measured mismatch "
             "(the twin diverged, or the prediction does not converge) counts as an unbounded one "
             "(`twin/validation/mismatch_statistics.py`).", ""]
    first = next(iter(stats["controllers"].values()))
    qs = [q["q"] for q in first["max_rad"]["quantiles"]]
    rows = []
    for c in controllers:
        for metric in stats["metrics"]:
            m = stats["controllers"][c][metric]
            e = m["exceedance"]
            rows.append((c, metric, m["unmeasured"], f"{e['exceedances']}/{e['samples']}",
                         f"{_percent(e['estimate'])} [{_percent(e['low'])}, {_percent(e['high'])}]",
                         *(f"{_fmt(q['estimate'])} {_interval(q['low'], q['high'])}" for q in m["quantiles"])))
    lines += _table(("controller", "mismatch", "unmeasured", f"> {thr:g} rad", f"P(> {thr:g} rad) [{conf}]",
                     *(f"q{100 * q:g} (rad) [{conf}]" for q in qs)), rows)
    lines += ["", "Influence of each drawn parameter on the mismatch: Spearman's rank correlation / the "
              "first-order sensitivity index (the share of the mismatch's variance that the parameter alone "
              "explains, binned conditional variance over the samples with a measured mismatch; "
              "`twin/validation/statistics.py`). The static LuGre levels move with the Coulomb ones.", ""]
    rows = []
    for c in controllers:
        for metric in stats["metrics"]:
            m = stats["controllers"][c][metric]
            inf = m["influence"]
            rows.append((c, metric, inf["samples"], inf["bins"], dominant_parameter(m) or "—",
                         *(f"{_two(inf['parameters'][p]['spearman'])} / {_two(inf['parameters'][p]['first_order'])}"
                           for p in INFLUENCE_PARAMETERS)))
    lines += _table(("controller", "mismatch", "samples", "bins", "largest index", *INFLUENCE_PARAMETERS), rows)
    return lines + [""]


def question_section(q: Mapping, controllers: Sequence[str]) -> list[str]:
    """The question the run stopped on, each design's decision and the looks taken."""
    what = f"P({q['metric']} > {q['threshold_rad']:g} rad) < {q['exceedance_limit']:g}"
    lines = ["### The question: " + what, "",
             f"Looked at after {', '.join(map(str, q['schedule']))} samples, each look a one-sided "
             f"Clopper-Pearson bound at {q['level_per_look']:.3g} (the union bound over the {len(q['schedule'])} "
             f"looks: every decision right with probability >= {q['confidence']:.0%}, per design; "
             "`twin/validation/question.py`). "
             + (f"Every design decided: stopped after {q['stopped_at']} samples."
                if q["decided"] else f"Not every design decided after {q['stopped_at']} samples."), ""]
    rows = [(c, d["decision"], d["decided_at"] or "—", d["exceedances"], f"[{_fmt(d['low'])}, {_fmt(d['high'])}]")
            for c, d in ((c, q["controllers"][c]) for c in controllers)]
    lines += _table(("controller", "decision", "after samples", "above the threshold", "bounds (L, U)"), rows)
    return lines + [""]


def monte_carlo_section(mc: Mapping, scenario: Scenario, controllers: Sequence[str],
                        figures: Sequence[tuple[str, str]], statistics: Mapping | None = None,
                        question: Mapping | None = None) -> list[str]:
    s = scenario.validation.monte_carlo
    summary = mc["summary"]
    lines = [f"{mc['samples']} samples ({s.sampling.value} sampling, the same samples for every design), "
             f"seed {s.seed}: inertias uniform over the box, backlash "
             f"+-{s.backlash_pct:g} %, LuGre levels +-{s.friction_pct:g} % per disc, belt stiffnesses "
             f"+-{s.stiffness_pct:g} % (uniform); the twin with the scenario's effects, at the Monte Carlo's "
             f"physics step ({s.physics_integrator.value} at {s.physics_timestep:g} s; the reference runs: "
             f"{scenario.physics_integrator.value} at {scenario.physics_timestep:g} s), stepped by the "
             f"{s.backend} backend; the mismatch "
             "against the reduced linear model at each sample's parameters, driven by the same "
             "controller under the same loop."
             + (f" Fault injected (K_L x {s.fault_K_L_scale:g}) into samples {list(s.fault_samples)}."
                if s.fault_samples else ""), ""]
    rows = []
    for c in controllers:
        st = summary["controllers"][c]
        rows.append((c, st["statuses"]["ok"], st["statuses"]["not_settled"], st["statuses"]["unstable"],
                     st["statuses"]["diverged"], st["unpredicted"]))
    lines += _table(("controller", "ok", "not settled", "unstable", "diverged", "completed, unpredicted"), rows)
    lines += ["", "Distributions (q05 / q50 / q95 / max):", ""]
    rows = []
    for c in controllers:
        st = summary["controllers"][c]
        for group, label in (("performance", "twin"), ("mismatch", "mismatch")):
            for k, d in st[group].items():
                if d["count"]:
                    rows.append((c, f"{label}: {k}", d["count"],
                                 f"{_fmt(d['q05'])} / {_fmt(d['q50'])} / {_fmt(d['q95'])} / {_fmt(d['max'])}"))
    lines += _table(("controller", "quantity", "samples", "q05 / q50 / q95 / max"), rows) + [""]
    if question is not None:
        lines += question_section(question, controllers)
    if statistics is not None:
        lines += statistics_section(statistics, controllers)
    for title, path in figures:
        lines += [f"![{title}]({path})", ""]
    failures = summary["failures"]
    lines += [f"### Failed samples ({len(failures)})", ""]
    if failures:
        lines += _table(("sample", "controller", "status", "cause", "fault", *SAMPLE_PARAMETERS),
                        [(f["sample"], f["controller"], f["status"], f["cause"], f["fault_injected"],
                          *(f["parameters"][k] for k in SAMPLE_PARAMETERS)) for f in failures])
    else:
        lines.append("None.")
    return lines + [""]


def validation_report(*, scenario: Scenario, document: Mapping, figures: Mapping[str, str],
                      designs: Sequence[str] = ()) -> str:
    """The whole ``report.md``; ``figures`` maps a figure's role (``budget``, ...) to its path;
    ``designs`` the design set's section (:meth:`twin.design.design_set.DesignSet.report_section`)."""
    controllers = document["controllers"]
    passed = document["passed"]
    not_run = document.get("not_run") or []
    undecided = document.get("undecided") or []
    lines = [f"# belt-twin validate: scenario `{scenario.name}`", "",
             f"**{'FAIL' if not passed else 'PASS of what ran' if not_run or undecided else 'PASS'}** "
             f"(exit code {document['exit_code']})"
             + (f"; not run: {', '.join(not_run)}" if not_run else "")
             + (f"; undecided: {', '.join(undecided)}" if undecided else "") + ". "
             f"{scenario.duration:g} s runs of a {scenario.reference:.4g} rad step, controller every "
             f"{scenario.control_period * 1e3:g} ms, physics step {scenario.physics_timestep * 1e3:g} ms; "
             f"controllers {', '.join(controllers)}; the reduced model's K_L x "
             f"{scenario.validation.reduced_K_L_scale:g}.", "",
             *designs, "## Verdicts", "", *verdict_section(document["verdicts"]), "",
             "## 1. Consistency: the twin with every effect off is the reduced linear model", "",
             *consistency_section(document["consistency"]), ""]
    if document["budget"] is None:
        lines += ["## 2. Mismatch budget", "", "Not run: the consistency check failed.", "",
                  "## 3. Monte Carlo", "", "Not run: the consistency check failed.", ""]
    else:
        lines += ["## 2. Mismatch budget", "", *budget_section(document["budget"], controllers,
                                                                figures.get("budget")), "",
                  "## 3. Monte Carlo", ""]
        figs = [(t, figures[k]) for k, t in (("mismatch", "Monte Carlo mismatch"),
                                              ("samples", "Monte Carlo samples")) if k in figures]
        if document["monte_carlo"]["samples"]:
            lines += monte_carlo_section(document["monte_carlo"], scenario, controllers, figs,
                                         document.get("statistics"), document.get("question"))
        else:
            lines += ["Not run: 0 samples (`validation.monte_carlo.samples`, `--samples`).", ""]
    lines += ["## Reproduce", "", "```sh",
              "belt-twin validate --scenario scenario.toml   # samples, seed and thresholds are in it",
              "```", "",
              f"Budget entries: {', '.join(e.name for e in ENTRIES)}.", ""]
    return "\n".join(lines)
