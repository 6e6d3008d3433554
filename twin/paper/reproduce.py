"""The main job: design the three controllers, run each on both plants at every case,
write the whole run folder (docs/run-folder.md).

Everything is built in a hidden folder beside the target and renamed into place
at the end (:func:`twin.runs.folder.atomic_run_folder`): a failed or interrupted
run leaves no partial run folder behind.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from twin.paper.claims import Verdict, backlash_sensitivity_verdict, converges_earlier, friction_at_start
from twin.paper.figures import PAPER_FIGURES, cases_load_angle_png, mismatch_png, paper_figure_png
from twin.paper.report import reproduce_report
from twin.presentation.summary import NOT_RUN, FileEntry, MetricTable, Summary, VerdictLine, cell
from twin.process.progress import Progress
from twin.review import write_session
from twin.engine.scalar import run_closed_loop
from twin.paper.design_set import resolve_designs
from twin.design.design_set import MATCHED, DesignSet
from twin.design.designs import controllers_json
from twin.runs.folder import (COMPARISON_FILE, CONTROLLERS_FILE, EFFORT_DIR, FIGURE_DIR, METRICS_FILE, PLANTS,
                              REPORT_FILE, SCENARIO_FILE, SESSION_FILE, TRAJECTORY_DIR, VIDEO_DIR, RunKey,
                              atomic_run_folder)
from twin.runs.metrics import StepMetrics, trajectory_metrics
from twin.runs.mismatch import load_angle_mismatch
from twin.scenario import Scenario

CASES_FIGURE = "cases_load_angle.png"
MISMATCH_FILE = "mismatch.json"
MISMATCH_FIGURE = "mismatch_load_angle.png"


@dataclass(frozen=True)
class ReproduceResult:
    """Where the run folder went, what it holds, and what the terminal summary shows."""

    path: Path
    runs: int
    seconds: float
    paper_case: str  # the case the paper's figures and verdicts are at
    verdicts: tuple[Verdict, ...]
    metrics: Mapping[RunKey, StepMetrics]
    comparison_seconds: float = 0.0  # of which the fair comparison
    designs: DesignSet | None = None  # the design set that ran


def run_all(scenario: Scenario, designs, *, progress: Progress, done: Mapping | None = None) -> dict:
    """Every ``(controller, plant_kind, case)`` trajectory of the scenario, in a stable order.

    ``done`` holds runs already made (the comparison's twin runs of the same
    designs): they are taken as they are (the runs are deterministic).
    """
    done = done or {}
    trajectories = {}
    for name, design in designs.items():
        for case in scenario.box.cases():
            for plant_kind in PLANTS:
                progress.restart_clock()
                key = RunKey(name, plant_kind, case.name)
                if key in done:  # no work of its own: no time shown
                    trajectories[key] = done[key]
                    progress.step(f"{name} on the {plant_kind} at {case.name} (the fair comparison's run)",
                                  timed=False)
                    continue
                trajectories[key] = run_closed_loop(scenario=scenario, design=design, plant_kind=plant_kind,
                                                    case=case)
                progress.step(f"{name} on the {plant_kind} at {case.name}")
    return trajectories


def reproduce(scenario: Scenario, out: str | Path, *, video: bool = False,
              progress: Progress | None = None, designs: Mapping | None = None,
              workers: int | None = 1) -> ReproduceResult:
    """Run the whole job for ``scenario`` into the run folder ``out``.

    Parameters
    ----------
    scenario
        The scenario (``Scenario()`` is the paper's).
    out
        The run folder to write (replaced if it is an earlier run folder).
    video
        Also render each controller's twin run at the paper's case to MP4 (``video/``).
    progress
        Progress display; a silent one by default.
    designs
        The design set to run (:class:`~twin.design.design_set.DesignSet`, e.g.
        stored designs, ``--design``); by default the scenario's
        (:func:`twin.paper.design_set.resolve_designs`: the effort-matched
        designs of the fair comparison run here, or the hand-weighted ones of
        ``[design]`` with ``comparison.reproduce_designs = "hand"``). The fair
        comparison runs in every case.
    workers
        Worker processes of the comparison (:func:`twin.paper.comparison.study.run_comparison`).
    """
    from twin.paper.comparison.folder import write_comparison
    from twin.paper.comparison.presentation import counts_effort_note
    from twin.paper.comparison.study import comparison_steps, run_comparison

    from controllers.registry import default_names

    cases = tuple(c.name for c in scenario.box.cases())
    n_designs = len(default_names()) if designs is None else len(designs.designs)
    n_runs = n_designs * len(cases) * len(PLANTS)
    progress = progress or Progress(0, enabled=False)
    progress.total = n_designs + n_runs + (n_designs if video else 0)  # run_comparison adds its own steps
    n_comparison = comparison_steps(scenario)
    # the words and the counter agree: every step counted is named here
    progress.note(f"reproduce: {progress.total + n_comparison} steps: the fair comparison's {n_comparison} "
                  f"(matching, twin runs, backlash, fronts), then {n_designs} designs and {n_runs} runs"
                  + (f", then {n_designs} videos" if video else ""))
    with atomic_run_folder(out) as run:
        run.write_scenario(scenario)
        t0 = time.perf_counter()
        comparison = run_comparison(scenario, workers=workers, progress=progress)
        comparison_seconds = time.perf_counter() - t0
        twin_runs = {}
        if designs is None:
            designs = resolve_designs(scenario, comparison=comparison)
        design_set, designs = designs, dict(designs.designs)
        twin_runs = {RunKey(name, "twin", case): traj for name, d in comparison.designs.items()
                     if designs.get(name) is d.design for case, (traj, _) in d.runs.items()}
        for name in designs:  # designed (or matched) above: no time of its own
            progress.step(design_set.design_line(name), timed=False)
        run.write_bytes(CONTROLLERS_FILE, controllers_json(designs))
        controllers = {name: d.to_dict() for name, d in designs.items()}

        trajectories = run_all(scenario, designs, progress=progress, done=twin_runs)
        metrics = {}
        for key, traj in trajectories.items():
            run.write_trajectory(traj, controller=key.controller, plant_kind=key.plant_kind, case=key.case)
            metrics[key] = trajectory_metrics(traj)
        run.write_metrics(metrics, design_set)

        mismatches = {(name, case): load_angle_mismatch(
                    trajectories[RunKey(name, "twin", case)], trajectories[RunKey(name, "reduced", case)],
                    twin_metrics=metrics[RunKey(name, "twin", case)],
                    reduced_metrics=metrics[RunKey(name, "reduced", case)])
                for name in designs for case in cases}
        run.write_json(MISMATCH_FILE, {f"{c}__{case}": g.to_dict() for (c, case), g in mismatches.items()})

        figures = {}
        paper = scenario.box.paper_case().name
        label = scenario.box.label(paper)
        by_plant = {(k.controller, k.plant_kind): t for k, t in trajectories.items() if k.case == paper}
        for spec in PAPER_FIGURES:
            run.write_figure(spec.filename, paper_figure_png(
                spec, by_plant, case=label, reference=scenario.reference, backlash=scenario.plant.backlash,
                torque_limit=scenario.plant.torque_limit))
            figures[f"{spec.title} ({label})"] = f"{FIGURE_DIR}/{spec.filename}"
        keyed = {(k.controller, k.plant_kind, k.case): t for k, t in trajectories.items()}
        labels = {c.name: f"{scenario.box.label(c.name)}\nJ_d* {c.J_d_star:.3g}, J_l {c.J_l:.3g} kg m^2"
                  for c in scenario.box.cases()}
        run.write_figure(CASES_FIGURE, cases_load_angle_png(keyed, cases=cases, reference=scenario.reference,
                                                            labels=labels))
        figures["Load angle at every case"] = f"{FIGURE_DIR}/{CASES_FIGURE}"
        run.write_figure(MISMATCH_FIGURE, mismatch_png(keyed, cases=cases))
        figures["Model mismatch"] = f"{FIGURE_DIR}/{MISMATCH_FIGURE}"

        doc, fair = write_comparison(run, comparison)
        matched = design_set.source == MATCHED
        if not matched:
            fair = other_designs_fair_section(doc, design_set)
        designs_text = [*design_set.report_section(), *([f"{counts_effort_note(doc)}.", ""] if matched else [])]

        verdicts = []
        sensitivity = backlash_costs(scenario, designs, trajectories, metrics, case=scenario.box.paper_case())
        for plant_kind in PLANTS:
            at = {name: metrics[RunKey(name, plant_kind, paper)] for name in designs}
            verdicts.append(converges_earlier(at, plant_kind=plant_kind, case=paper))
            verdicts.append(backlash_sensitivity_verdict(sensitivity[plant_kind], plant_kind=plant_kind, case=paper))
            verdicts.append(friction_at_start({name: trajectories[RunKey(name, plant_kind, paper)] for name in designs},
                                              plant_kind=plant_kind, case=paper))

        videos = []
        if video:
            from twin.render import render_run_videos  # imported only when asked: GL and PyAV

            for name, path in render_run_videos(run=run, scenario=scenario, case=paper,
                                                trajectories={n: trajectories[RunKey(n, "twin", paper)]
                                                              for n in designs}):
                videos.append(path)
                progress.step(f"rendered {name} at {paper}")

        run.write_text(REPORT_FILE, reproduce_report(
            scenario=scenario, controllers=controllers, metrics=metrics, mismatches=mismatches, verdicts=verdicts,
            figures=figures, videos=videos, cases=cases, design_set=design_set, designs=designs_text, fair=fair,
            lmi_claim_1=(doc.get("lmi_family") or {}).get("claim_1") if matched else None))
        write_session(run.partial, title=run.final.name)
        final = run.final
    return ReproduceResult(path=final, runs=n_runs, seconds=progress.elapsed, paper_case=paper,
                           verdicts=tuple(verdicts), metrics=metrics, comparison_seconds=comparison_seconds,
                           designs=design_set)


#: What the fair comparison's files and section are when the design set run is not the matched one.
NOT_THE_DESIGNS_RUN = "of the effort-matched designs, not of the designs run"


def other_designs_fair_section(doc: Mapping, design_set: DesignSet) -> list[str]:
    """The "Fair comparison" section of a folder whose design set is not the matched one (docs/designs.md):
    headed as the comparison of the effort-matched designs, the designs run named, the sentence on
    ``trajectories/`` as the same designs left out."""
    from twin.paper.comparison.presentation import FRONT_FIGURE, fair_comparison_section

    body = fair_comparison_section(doc, figure=f"{FIGURE_DIR}/{FRONT_FIGURE}", same_designs=False)
    return [f"## Fair comparison ({NOT_THE_DESIGNS_RUN})", "",
            f"This section, `{COMPARISON_FILE}` and `{EFFORT_DIR}/` are {NOT_THE_DESIGNS_RUN}: the designs run "
            f"(`{CONTROLLERS_FILE}`, `{TRAJECTORY_DIR}/`, the claims above) are the design set "
            f"`{design_set.source}` (Designs, above), whose `W_e` and certified words may differ from these.",
            *body[1:]]


def backlash_costs(scenario: Scenario, designs: Mapping, trajectories: Mapping[RunKey, object],
                   metrics: Mapping[RunKey, StepMetrics], *, case) -> dict[str, dict[str, dict]]:
    """Per plant and design, what the backlash costs the run at ``case``: the same run with the backlash closed.

    The twin with its slack hinge engaged (``physical_backlash = false``), the
    reduced model without its dead zone (``dead_zone = false``):
    :class:`twin.paper.comparison.front.BacklashSensitivity` as a dict.
    """
    from twin.paper.comparison.front import backlash_sensitivity

    closed = {"twin": (scenario, dataclasses.replace(scenario.effects, physical_backlash=False)),
              "reduced": (dataclasses.replace(scenario, reduced=dataclasses.replace(scenario.reduced,
                                                                                     dead_zone=False)), None)}
    out = {}
    for plant_kind, (sc, effects) in closed.items():
        out[plant_kind] = {}
        for name, design in designs.items():
            key = RunKey(name, plant_kind, case.name)
            shut = run_closed_loop(scenario=sc, design=design, plant_kind=plant_kind, case=case, effects=effects)
            out[plant_kind][name] = backlash_sensitivity(trajectories[key], shut, iae_with_backlash=metrics[key].iae,
                                                    iae_backlash_closed=trajectory_metrics(shut).iae).to_dict()
    return out


#: The run folder's files as the terminal summary lists them.
SUMMARY_FILES = (
    FileEntry(REPORT_FILE, "the verdicts, the tables and the figures"),
    FileEntry(FIGURE_DIR, "the paper's Figures 5-8, every case, the mismatch"),
    FileEntry(TRAJECTORY_DIR, "every run at the control rate (columns in docs/run-folder.md)"),
    FileEntry(METRICS_FILE, "step metrics of every run"),
    FileEntry(MISMATCH_FILE, "twin minus reduced model per controller and case"),
    FileEntry(CONTROLLERS_FILE, "gains, objectives and certificates"),
    FileEntry(COMPARISON_FILE, "the fair comparison: matched W_e, effort, metrics, backlash cost, fronts"),
    FileEntry(EFFORT_DIR, "the fair comparison's effort runs (twin, exact angles)"),
    FileEntry(SCENARIO_FILE, "every parameter: --scenario gives the same numbers"),
    FileEntry(VIDEO_DIR, "MP4 of the twin runs"),
    FileEntry(SESSION_FILE, "the Rerun recording"),
)


def key_metrics_table(metrics: Mapping[RunKey, StepMetrics], *, case: str, title: str) -> MetricTable:
    """Every controller on both plants at ``case``: the step metrics that decide the verdicts."""
    rows = tuple((k.controller, k.plant_kind, cell(m.settling_time_s), cell(m.overshoot_pct),
                  cell(m.steady_state_error_rad), cell(m.limit_cycle_pp_rad), cell(m.peak_torque_nm))
                 for k, m in metrics.items() if k.case == case)
    return MetricTable(title=title, header=("controller", "plant", "settling (s)", "overshoot (%)",
                                            "steady-state error (rad)", "oscillation p-p (rad)",
                                            "peak torque (N m)"), rows=rows)


def verdict_line(v: Verdict) -> VerdictLine:
    """A claim's verdict as one terminal line: the controller judged, the claim, plant, the numbers."""
    return VerdictLine(holds=NOT_RUN if v.holds is None else v.holds, subject=v.controller,
                       text=f"{v.claim} ({v.plant_kind}): {v.measured}")


def summary_files(design_set: DesignSet | None) -> tuple[FileEntry, ...]:
    """:data:`SUMMARY_FILES`, the fair comparison's said to be of the matched designs when the set run is another."""
    if design_set is None or design_set.source == MATCHED:
        return SUMMARY_FILES
    return tuple(FileEntry(f.relpath, f"{f.what}, {NOT_THE_DESIGNS_RUN}")
                 if f.relpath in (COMPARISON_FILE, EFFORT_DIR) else f for f in SUMMARY_FILES)


def reproduce_summary(result: ReproduceResult, *, label: str | None = None) -> Summary:
    """The terminal summary of a finished :func:`reproduce` (:mod:`twin.presentation.summary`)."""
    label = label or result.paper_case
    return Summary(
        command="reproduce", headline=f"{result.runs} runs in {result.seconds:.1f} s",
        designs=() if result.designs is None else result.designs.lines(), folder=result.path, verdicts=tuple(verdict_line(v) for v in result.verdicts),
        table=key_metrics_table(result.metrics, case=result.paper_case, title=f"Key metrics at {label}"),
        files=summary_files(result.designs), next_steps=(f"belt-twin review {result.path}",))
