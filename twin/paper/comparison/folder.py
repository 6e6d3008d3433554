"""The comparison written into a run folder, and ``belt-twin compare``'s whole folder."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from twin.paper.comparison.presentation import (FRONT_FIGURE, compare_summary, fair_comparison_section,
                                                front_png)
from twin.paper.comparison.study import Comparison, run_comparison
from twin.paper.report import metrics_section
from twin.process.progress import Progress
from twin.paper.design_set import resolve_designs
from twin.design.design_set import MATCHED, DesignSet
from twin.design.designs import controllers_json
from twin.runs.folder import (COMPARISON_FILE, CONTROLLERS_FILE, EFFORT_DIR, FIGURE_DIR, REPORT_FILE,
                              RunFolderWriter, RunKey, atomic_run_folder)
from twin.scenario import Scenario


def write_comparison(run: RunFolderWriter, comparison: Comparison) -> tuple[dict, list[str]]:
    """``comparison.json``, the effort runs (``effort/<design>__twin__<case>.csv``, exact angles) and
    ``figures/front_iae_torque.png``; the document and the report section."""
    doc = comparison.to_dict()
    for name, d in comparison.designs.items():
        for case, (traj, _) in d.effort_runs.items():
            traj.write_csv(run.path_for(f"{EFFORT_DIR}/{RunKey(name, 'twin', case).stem}.csv"))
    run.write_json(COMPARISON_FILE, doc)
    run.write_figure(FRONT_FIGURE, front_png(doc))
    return doc, fair_comparison_section(doc, figure=f"{FIGURE_DIR}/{FRONT_FIGURE}")


@dataclass(frozen=True)
class CompareResult:
    """Where ``belt-twin compare`` wrote, and its ``comparison.json`` document."""

    path: Path
    document: dict
    seconds: float
    designs: DesignSet  # the matched designs


def compare(scenario: Scenario, out: str | Path, *, workers: int | None = 1,
            progress: Progress | None = None) -> CompareResult:
    """The comparison alone, into the run folder ``out``.

    Writes ``scenario.toml``, ``controllers.json`` (the matched designs,
    readable by ``--design``), ``comparison.json``, ``metrics.json``, the
    twin trajectories of the matched designs at every case (encoder counts) and
    their effort runs (``effort/``, exact angles), the front figure and
    ``report.md``; atomically.
    """
    t0 = time.perf_counter()
    with atomic_run_folder(out) as run:
        run.write_scenario(scenario)
        comparison = run_comparison(scenario, workers=workers, progress=progress)
        design_set = resolve_designs(scenario, tuple(comparison.designs), comparison=comparison, source=MATCHED)
        run.write_bytes(CONTROLLERS_FILE, controllers_json(design_set.designs))
        metrics = {}
        for name, d in comparison.designs.items():
            for case, (traj, m) in d.runs.items():
                key = RunKey(name, "twin", case)
                run.write_trajectory(traj, controller=name, plant_kind="twin", case=case)
                metrics[key] = m
        run.write_metrics(metrics, design_set)
        doc, section = write_comparison(run, comparison)
        cases = tuple(c.name for c in scenario.box.cases())
        run.write_text(REPORT_FILE, "\n".join(
            [f"# belt-twin compare: scenario `{scenario.name}`", "", *design_set.report_section(), *section,
             "## Step metrics of the matched designs (twin)", "", *metrics_section(metrics, cases)[1:], ""]))
        final = run.final
    return CompareResult(path=final, document=doc, seconds=time.perf_counter() - t0, designs=design_set)


def summary(result: CompareResult):
    """The terminal summary of a finished :func:`compare` (:mod:`twin.presentation.summary`)."""
    return compare_summary(result.document, folder=result.path, seconds=result.seconds,
                           designs=result.designs.lines())
