"""The main job: design the three controllers, run each on both plants at every case,
write the whole run folder (DESIGN.md, "What a run leaves behind").

Everything is built in a hidden folder beside the target and renamed into place
at the end (:func:`twin.runfolder.atomic_run_folder`): a failed or interrupted
run leaves no partial run folder behind.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from twin.claims import converges_earlier, friction_at_start
from twin.closed_loop import run_closed_loop
from twin.designs import controllers_json, design_all
from twin.figures import PAPER_FIGURES, cases_load_angle_png, mismatch_png, paper_figure_png
from twin.metrics import trajectory_metrics
from twin.mismatch import load_angle_gap
from twin.progress import Progress
from twin.report import reproduce_report
from twin.review import write_session
from twin.runfolder import CONTROLLERS_FILE, FIGURE_DIR, PLANTS, REPORT_FILE, RunKey, atomic_run_folder
from twin.scenario import Scenario

CASES_FIGURE = "cases_load_angle.png"
MISMATCH_FIGURE = "mismatch_load_angle.png"


@dataclass(frozen=True)
class ReproduceResult:
    """Where the run folder went and what it holds."""

    path: Path
    runs: int
    seconds: float
    comparison_seconds: float  # of which the fair comparison


def run_all(scenario: Scenario, designs, *, progress: Progress, done: dict | None = None) -> dict:
    """Every ``(controller, plant, case)`` trajectory of the scenario, in a stable order.

    ``done`` holds runs already made (the comparison's twin runs of the same
    designs): they are taken as they are (the runs are deterministic).
    """
    done = done or {}
    trajectories = {}
    for name, design in designs.items():
        for case in scenario.box.cases():
            for plant in PLANTS:
                key = RunKey(name, plant, case.name)
                trajectories[key] = done[key] if key in done else run_closed_loop(
                    scenario=scenario, design=design, plant=plant, case=case)
                progress.step(f"{name} on the {plant} at {case.name}")
    return trajectories


def reproduce(scenario: Scenario, out: str | Path, *, video: bool = False,
              progress: Progress | None = None, designs: dict | None = None,
              workers: int | None = 1) -> ReproduceResult:
    """Run the whole job for ``scenario`` into the run folder ``out``.

    Parameters
    ----------
    scenario
        The scenario (``Scenario()`` is the paper's).
    out
        The run folder to write (replaced if it is an earlier run folder).
    video
        Also render the nominal twin run of each controller to MP4 (``video/``).
    progress
        Progress display; a silent one by default.
    designs
        Stored designs to run (``--design``, :func:`twin.stored_designs.load_designs`);
        by default the effort-matched designs of the comparison
        (``comparison.reproduce_designs = "matched"``) or the hand-weighted ones
        of ``[design]`` (``"hand"``).
    workers
        Worker processes of the comparison (:func:`twin.comparison.study.run_comparison`).
    """
    from twin.comparison.folder import write_comparison
    from twin.comparison.study import run_comparison

    cases = tuple(c.name for c in scenario.box.cases())
    n_runs = 3 * len(cases) * len(PLANTS)
    progress = progress or Progress(0, enabled=False)
    progress.total = 3 + n_runs + (3 if video else 0)
    with atomic_run_folder(out) as run:
        run.write_scenario(scenario)
        t0 = time.perf_counter()
        comparison = run_comparison(scenario, workers=workers, progress=progress)
        comparison_seconds = time.perf_counter() - t0
        twin_runs = {}
        if designs is not None:
            source = "stored"
        elif scenario.comparison.reproduce_designs == "matched":
            source = "matched"
            designs = {name: d.design for name, d in comparison.designs.items()}
            twin_runs = {RunKey(name, "twin", case): traj for name, d in comparison.designs.items()
                         for case, (traj, _) in d.runs.items()}
        else:
            source = "hand"
            designs = design_all(scenario)
        for name, d in designs.items():
            progress.step(f"{source} design {name}: {d.bound_name} = {d.bound:.4g}")
        run.write_bytes(CONTROLLERS_FILE, controllers_json(designs))
        controllers = {name: d.to_dict() for name, d in designs.items()}

        trajectories = run_all(scenario, designs, progress=progress, done=twin_runs)
        metrics = {}
        for key, traj in trajectories.items():
            run.write_trajectory(traj, controller=key.controller, plant=key.plant, case=key.case)
            metrics[key] = trajectory_metrics(traj)
        run.write_metrics(metrics)

        gaps = {(name, case): load_angle_gap(
                    trajectories[RunKey(name, "twin", case)], trajectories[RunKey(name, "reduced", case)],
                    twin_metrics=metrics[RunKey(name, "twin", case)],
                    reduced_metrics=metrics[RunKey(name, "reduced", case)])
                for name in designs for case in cases}
        run.write_json("mismatch.json", {f"{c}__{case}": g.to_dict() for (c, case), g in gaps.items()})

        figures = {}
        nominal = scenario.box.nominal().name
        by_plant = {(k.controller, k.plant): t for k, t in trajectories.items() if k.case == nominal}
        for spec in PAPER_FIGURES:
            run.write_figure(spec.filename, paper_figure_png(
                spec, by_plant, case=nominal, reference=scenario.reference, alpha=scenario.plant.backlash))
            figures[f"{spec.title} ({nominal})"] = f"{FIGURE_DIR}/{spec.filename}"
        keyed = {(k.controller, k.plant, k.case): t for k, t in trajectories.items()}
        run.write_figure(CASES_FIGURE, cases_load_angle_png(keyed, cases=cases, reference=scenario.reference))
        figures["Load angle at every case"] = f"{FIGURE_DIR}/{CASES_FIGURE}"
        run.write_figure(MISMATCH_FIGURE, mismatch_png(keyed, cases=cases))
        figures["Model mismatch"] = f"{FIGURE_DIR}/{MISMATCH_FIGURE}"
        _, fair = write_comparison(run, comparison)

        verdicts = []
        for plant in PLANTS:
            at = {name: metrics[RunKey(name, plant, nominal)] for name in designs}
            verdicts.append(converges_earlier(at, plant=plant, case=nominal))
        verdicts.append(comparison.verdicts()[1])  # the backlash's cost, measured on the twin
        for plant in PLANTS:
            verdicts.append(friction_at_start(trajectories[RunKey("hinf", plant, nominal)],
                                              plant=plant, case=nominal))

        videos = []
        if video:
            from twin.render import render_run_videos  # imported only when asked: GL and PyAV

            for name, path in render_run_videos(run=run, scenario=scenario, case=nominal,
                                                trajectories={n: trajectories[RunKey(n, "twin", nominal)]
                                                              for n in designs}):
                videos.append(path)
                progress.step(f"rendered {name} at {nominal}")

        run.write_text(REPORT_FILE, reproduce_report(
            scenario=scenario, controllers=controllers, metrics=metrics, gaps=gaps, verdicts=verdicts,
            figures=figures, videos=videos, cases=cases, designs=DESIGN_SOURCES[source], fair=fair))
        write_session(run.partial, title=run.final.name)
        final = run.final
    return ReproduceResult(path=final, runs=n_runs, seconds=progress.elapsed,
                           comparison_seconds=comparison_seconds)


DESIGN_SOURCES = {
    "matched": "the effort-matched designs of the fair comparison (`comparison.reproduce_designs = \"matched\"`)",
    "hand": "the hand-weighted designs of `[design]` (`comparison.reproduce_designs = \"hand\"`; not at equal "
            "effort: see the fair comparison)",
    "stored": "stored designs (`--design`)",
}
