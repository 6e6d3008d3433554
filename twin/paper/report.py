"""``report.md`` of a reproduce run: what ran, the tables, the figures, the verdicts."""

from __future__ import annotations

import math
from typing import Callable, Iterable, Mapping

from twin.paper import headline
from twin.paper.claims import Verdict
from twin.presentation.tables import markdown_table
from twin.design.design_set import CERTIFIED_WORDS, CHECK_WORDS, OUTCOME, STORED, DesignSet
from twin.engine.loop import effects_label
from twin.runs.folder import RunKey
from twin.runs.metrics import METRIC_KEYS, StepMetrics
from twin.runs.mismatch import LoadAngleMismatch
from twin.scenario import Scenario


MARGIN_HEADER = ("disk margin at the plant input: gain (dB) / phase (deg)", "gain margin (x)",
                 "delay margin (samples)")


def _margin(value) -> float:
    """A margin read back from JSON: infinite where written as ``null`` or ``"inf"`` (nothing limits it)."""
    return math.inf if value is None or value == "inf" else float(value)


def margin_cells(margins: list[dict] | None) -> tuple[str, str, str]:
    """The loop's smallest margins over the box (``loop_certificate.margins``), as table cells."""
    if not margins:
        return ("not run",) * 3
    unstable = [m for m in margins if m["unstable_points"]]
    if unstable:  # no margin: the nominal loop is unstable somewhere
        where = " and ".join(f"{'with' if m['friction'] else 'without'} friction" for m in unstable)
        return (f"none: unstable {where}",) * 3
    disk = min(margins, key=lambda m: _margin(m["disk_margin"]))
    delay = min(margins, key=lambda m: _margin(m["delay_margin_samples"]))
    return (f"{_margin(disk['disk_gain_margin_db']):.3g} / {_margin(disk['disk_phase_margin_deg']):.3g}",
            f"{min(_margin(m['gain_margin']) for m in margins):.3g}",
            f"{_margin(delay['delay_margin_samples']):.3g} ({delay['tolerated_delay_samples']} tolerated)")


def _sig(value: float, digits: int) -> str:
    """``value`` to ``digits`` significant digits, trailing zeros kept (``inf`` where nothing limits it)."""
    return "inf" if math.isinf(value) else f"{value:#.{digits}g}".rstrip(".")


def margin_record_cells(m: dict) -> tuple[str, str, str]:
    """One record of ``loop_certificate.margins`` (an operating point, with or without friction) as table cells,
    each with the point of the box where it is smallest: disk gain / phase (``alpha``), gain, delay (tolerated)."""
    if m["unstable_points"]:
        return (f"none: unstable at {', '.join(m['unstable_points'])}",) * 3
    return (f"{_sig(_margin(m['disk_gain_margin_db']), 3)} dB / {_sig(_margin(m['disk_phase_margin_deg']), 3)} deg "
            f"(`alpha` {_sig(_margin(m['disk_margin']), 4)}, {m['disk_worst_point']})",
            f"x{_sig(_margin(m['gain_margin']), 3)} ({m['gain_worst_point']})",
            f"{_sig(_margin(m['delay_margin_samples']), 3)} ({m['tolerated_delay_samples']}; "
            f"{m['delay_worst_point']})")


def margins_table(margins_of: Mapping[str, list[dict] | None]) -> list[str]:
    """Per design, every record of its loop's margins (``loop_certificate.margins``): the smallest over the box of
    each margin with the point that sets it, one column group per operating point and friction. Designs whose
    margins were not run are left out; ``[]`` when none has them."""
    designs = {name: m for name, m in margins_of.items() if m}
    if not designs:
        return []
    records = [(m["operating_point"], m["friction"]) for m in next(iter(designs.values()))]
    header = ["design"]
    for point, friction in records:
        where = f"{'with' if friction else 'without'} friction ({point})"
        header += [f"{where}: disk gain / phase", "gain margin", "delay margin (tolerated; where)"]
    rows = []
    for name, ms in designs.items():
        by = {(m["operating_point"], m["friction"]): m for m in ms}
        rows.append((f"`{name}`", *(c for r in records for c in margin_record_cells(by[r]))))
    return markdown_table(header, rows)


def controllers_section(controllers: Mapping[str, dict], design_set: DesignSet) -> list[str]:
    """The designs: objective, certified (every check of ``design_set``), fastest pole, margins, gains.

    The fastest pole is the design model's, at the vertices, from its
    certificate: for a stored design the file's value, labelled so (not
    recomputed from the stored gains).
    """
    rows = []
    for name, c in controllers.items():
        cert, loop = c.get("certificate") or {}, c.get("loop_certificate") or {}
        fastest = max((p["max_pole_magnitude"] for p in cert.get("vertices", ())), default=None)
        if fastest is not None and design_set.source == STORED:
            fastest = f"{fastest:.6g} (as stored, not recomputed)"
        failed = design_set.failed_checks(name)
        rows.append((name, c.get("objective") or "none", c.get(c.get("objective")), c["solver_status"],
                     CERTIFIED_WORDS[not failed] + ("" if not failed else ": " + "; ".join(
                         f"{CHECK_WORDS[f.name]} {OUTCOME[f.holds]}" for f in failed)),
                     "not run" if fastest is None else fastest,
                     *margin_cells(loop.get("margins")),
                     (f"state-space law, {len(c['A'])} states" if "K" not in c
                      else "[" + ", ".join(f"{k:.4g}" for row in c["K"] for k in row) + "]")))
    return markdown_table(("controller", "objective", "value", "solver", "certified",
                           "fastest design-model pole (rad/s)", *MARGIN_HEADER, "K"), rows)


def metrics_section(metrics: Mapping[RunKey, StepMetrics], cases: Iterable[str], *,
                    label: Callable[[str], str] = str) -> list[str]:
    """One table per case: controller x plant rows, the DESIGN metrics as columns."""
    lines: list[str] = []
    for case in cases:
        rows = [(k.controller, k.plant_kind, *m.to_dict().values())
                for k, m in metrics.items() if k.case == case]
        lines += ["", f"### {label(case)}", ""] + markdown_table(("controller", "plant", *METRIC_KEYS), rows)
    return lines


def mismatch_section(mismatches: Mapping[tuple[str, str], LoadAngleMismatch]) -> list[str]:
    """Twin minus reduced: the load-angle mismatch per controller and case."""
    rows = [(controller, case, g.rms_rad, g.max_rad, g.settling_time_diff_s,
             g.steady_state_error_diff_rad, g.limit_cycle_pp_diff_rad)
            for (controller, case), g in mismatches.items()]
    return markdown_table(("controller", "case", "RMS mismatch (rad)", "max mismatch (rad)", "settling diff (s)",
                   "steady-state error diff (rad)", "limit cycle diff (rad)"), rows)


def verdicts_section(verdicts: Iterable[Verdict], *, label: Callable[[str], str] = str) -> list[str]:
    """One item per claim and plant: the controller judged, the definition tested, the outcome, the numbers."""
    return [f"- **{v.claim}**: `{v.controller}` on the {v.plant_kind} at {label(v.case)}: "
            f"{headline.outcome(v.holds)}. Tested: {v.definition}. "
            f"Measured: {v.evidence}."
            for v in verdicts]


def reproduce_report(*, scenario: Scenario, controllers: Mapping[str, dict],
                     metrics: Mapping[RunKey, StepMetrics], mismatches: Mapping[tuple[str, str], LoadAngleMismatch],
                     verdicts: Iterable[Verdict], figures: Mapping[str, str], videos: Iterable[str] = (),
                     cases: Iterable[str], design_set: DesignSet, designs: Iterable[str] = (),
                     fair: Iterable[str] = (), lmi_claim_1: Mapping | None = None) -> str:
    """The whole ``report.md`` (figures referenced by their run-folder paths); ``design_set`` the
    designs that ran, ``designs`` its section (:meth:`twin.design.design_set.DesignSet.report_section`
    and notes), before the claims. It opens with the headline verdicts (:mod:`twin.paper.headline`,
    ``lmi_claim_1`` the LMI family's first claim), the list the README quotes."""
    cases = tuple(cases)
    verdicts = tuple(verdicts)
    sc = scenario
    lines = [
        f"# belt-twin reproduce: scenario `{sc.name}`",
        "",
        f"Every controller on both plants (the MuJoCo twin and the paper's reduced model) at the "
        f"cases {', '.join(cases)} ({sc.box.label(sc.box.paper_case().name)}: both inertias at their "
        f"minimum, the condition of the paper's figures): a {sc.reference:.4g} rad step of the load-disc reference, "
        f"{sc.duration:g} s, controller sampled every {sc.control_period * 1e3:g} ms "
        f"(physics step {sc.physics_timestep * 1e3:g} ms). Twin effects on: {effects_label(sc.effects)}. "
        f"Reduced model: dead zone {'on' if sc.reduced.dead_zone else 'off'}, LuGre {sc.reduced.lugre.value}.",
        "",
        "## Headline verdicts",
        "",
        headline.BEGIN,
        "",
        headline.headline_markdown(verdicts, lmi_claim_1).rstrip("\n"),
        "",
        headline.END,
        "",
        f"Step metrics at {sc.box.paper_case().name}, every controller on both plants (the units: the table "
        "at the end of this report):",
        "",
        headline.METRICS_BEGIN,
        "",
        headline.paper_case_metrics_markdown(metrics, sc.box.paper_case().name).rstrip("\n"),
        "",
        headline.METRICS_END,
        "",
        *designs,
        "## The paper's claims, measured",
        "",
        *verdicts_section(verdicts, label=sc.box.label),
        "",
        *fair,
        "## Controllers",
        "",
        *controllers_section(controllers, design_set),
        "",
        "## Figures",
        "",
    ]
    for title, path in figures.items():
        lines += [f"![{title}]({path})", ""]
    if videos:
        lines += ["## Videos", ""] + [f"- [{v}]({v})" for v in videos] + [""]
    lines += ["## Step metrics", "", "Settling in the 2 % band; `—`: did not settle within the run.",
              "`limit_cycle_pp_rad` is the tail's oscillation (a one-way creep counts 0; it shows in "
              "`tail_drift_rad`).",
              *metrics_section(metrics, cases, label=sc.box.label), "",
              "## Model mismatch (twin minus reduced model)", "", *mismatch_section(mismatches), ""]
    return "\n".join(lines)
