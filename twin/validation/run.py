"""``belt-twin validate``: consistency, mismatch budget, Monte Carlo; one run folder and a verdict.

The run folder (built atomically, :func:`twin.runs.folder.atomic_run_folder`)::

    scenario.toml       every parameter, the validation settings and thresholds included
    controllers.json    the three designs
    validation.json     the whole result (below); the same seed gives the same file
    report.md           verdicts, tables, figures
    figures/            budget.png, mc_mismatch.png, mc_samples.png
    trajectories/       <controller>__twin__<case>.csv: the twin with the scenario's effects;
                        <controller>__reduced__<case>.csv: the reduced linear model's prediction
                        under the same loop (the Monte Carlo's mismatch reference)
    metrics.json        the step metrics of those trajectories
    session.rrd         the Rerun recording of the folder (twin.review.write_session)

``validation.json``: ``format``, ``scenario``, ``design_set``
(:meth:`twin.design.design_set.DesignSet.to_dict`: the source, each design's
``W_e``, whether it is certified), ``controllers``, ``cases``,
``passed``, ``exit_code``, ``thresholds``, ``verdicts``
(:mod:`twin.validation.thresholds`), ``consistency``
(:mod:`twin.validation.consistency`), ``budget``
(:func:`twin.validation.budget.assemble`) and ``monte_carlo`` (``samples``,
``seed``, ``sampling``, ``backend`` (the engine backend that stepped it),
``summary`` of :func:`twin.validation.montecarlo.summarize` and
``records``, one per sample) and ``statistics``
(:func:`twin.validation.mismatch_statistics.mismatch_statistics`: per design
the exceedance probability of the mismatch threshold with its interval, the
quantiles with theirs, each drawn parameter's influence); ``budget``,
``monte_carlo`` and ``statistics`` are ``null`` when the consistency check
fails (their verdicts then say "not run", as the Monte Carlo's do with no
samples; ``statistics`` is ``null`` too with no samples), and ``question``
(:meth:`twin.validation.question.Question.to_dict`: the decisions, the looks
and the sample count it stopped at) when the Monte Carlo stops once decided
(``[validation.question] stop_when_decided``, ``--until-decided``), ``null``
otherwise. Nothing in it depends on the executor,
the number of workers, the chunking or the wall clock.

Every task (a consistency pair, a budget configuration, a chunk of samples,
in batches: :mod:`twin.validation.batches`) runs on the executor; each finished result is checkpointed
(:mod:`twin.engine.checkpoint`) so that an interrupted run, started
again with the same scenario, computes only what is missing.
"""

from __future__ import annotations

import contextlib
import functools
import math
import sys
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from twin.errors import ParameterError
from twin.process.progress import Progress
from twin.review import write_session
from twin.design.design_set import DesignSet
from twin.design.designs import controllers_json
from twin.runs.folder import (CONTROLLERS_FILE, FIGURE_DIR, REPORT_FILE, VALIDATION_FILE, RunKey,
                              atomic_run_folder)
from twin.runs.metrics import trajectory_metrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario
from twin.validation import budget as budget_mod
from twin.validation import tasks as work
from twin.engine.backends import DEFAULT_BACKEND, backend_device, check_backend
from twin.engine.batch import SimSpec
from twin.engine.checkpoint import Checkpoint, fingerprint
from twin.validation.consistency import ConsistencyResult, PairResidual, linearization_residual
from twin.process.executors import ExecutorKind, check_executor, open_executor
from twin.validation.figures import (BUDGET_FIGURE, MISMATCH_FIGURE, SAMPLES_FIGURE, budget_png, mismatch_png,
                                     samples_png)
from twin.validation.mismatch_statistics import mismatch_statistics
from twin.validation.question import question_verdicts
from twin.validation.montecarlo import summarize
from twin.validation.batches import planned_chunks, run_samples
from twin.engine.reduced_batch import predict_batch
from twin.validation.report import validation_report
from twin.engine.sweep import SweepCounts, Task, run_tasks
from twin.validation.thresholds import (consistency_verdicts, exit_code, failure_verdicts, mismatch_verdicts,
                                       not_run_verdicts)

FORMAT = "belt-twin validation 1"


@dataclass(frozen=True)
class ValidationResult:
    """Where the run folder went, the verdict, and how much was computed or resumed."""

    path: Path
    exit_code: int
    passed: bool
    computed: int  # task results computed by this run
    resumed: int  # task results read back from the checkpoint
    seconds: float
    document: Mapping = field(repr=False, default_factory=dict)  # validation.json, as written


def with_overrides(scenario: Scenario, *, samples: int | None = None, seed: int | None = None,
                   until_decided: bool = False, backend: str | None = None) -> Scenario:
    """``scenario`` with the command line's ``--samples``, ``--seed``, ``--until-decided`` and ``--backend``
    written into its validation section.

    ``--samples N`` is a fixed sample of ``N``: it turns the question's stopping
    rule off (``[validation.question] stop_when_decided``); ``--until-decided``
    turns it on, and the two together are refused (a fixed sample, or one that
    stops when decided).
    """
    if until_decided and samples is not None:
        raise ParameterError("--samples", samples, "no --samples with --until-decided (a fixed sample, or one "
                                                   "that stops when decided: [validation.question] max_samples)")
    mc = scenario.validation.monte_carlo
    try:
        mc = replace(mc, **{k: v for k, v in (("samples", samples), ("seed", seed), ("backend", backend))
                            if v is not None})
    except ParameterError as err:
        raise ParameterError(f"--{err.name}", err.value, err.expected) from None
    question = scenario.validation.question
    if until_decided or samples is not None:
        question = replace(question, stop_when_decided=until_decided)
    return replace(scenario, validation=replace(scenario.validation, monte_carlo=mc, question=question))


def check_scenario(scenario: Scenario) -> None:
    """Refuse what the validation cannot compare or run: a duration that is not a whole number of periods,
    a Monte Carlo backend that is not installed (:func:`twin.engine.backends.check_backend`)."""
    check_backend(scenario.validation.monte_carlo.backend, "validation.monte_carlo.backend")
    n = round(scenario.duration / scenario.control_period)
    if not math.isclose(n * scenario.control_period, scenario.duration, rel_tol=1e-9, abs_tol=0.0):
        raise ParameterError("duration", scenario.duration,
                             f"a whole multiple of control_period = {scenario.control_period} for validate "
                             "(the plants are compared at the control instants)")


# ------------------------------------------------------------------ the run


def _consistency(scenario, designs, executor, *, checkpoint, stored, progress, counts) -> ConsistencyResult:
    cases = scenario.box.cases()
    linearization = tuple(linearization_residual(scenario, case) for case in cases)
    tasks = [Task(work.pair_task, (scenario, d, case), (work.pair_key(name, case.name),),
                  f"consistency: {name} at {case.name}") for name, d in designs.items() for case in cases]
    pairs = run_tasks(executor, tasks, checkpoint=checkpoint, stored=stored, progress=progress, counts=counts)
    th = scenario.validation.thresholds
    return ConsistencyResult(linearization=linearization,
                             closed_loop=tuple(PairResidual.from_dict(v) for v in pairs.values()),
                             linearization_tolerance=th.linearization_rel_error, mismatch_tolerance=th.consistency_mismatch_rad)


def _budget(scenario, designs, executor, *, checkpoint, stored, progress, counts) -> dict:
    """The references the unfinished configurations need, then the configurations; assembled."""
    groups = [g for g in budget_mod.TASK_GROUPS if "budget/" + "+".join(g) not in stored]
    kinds = budget_mod.needed_references([c for g in groups for c in g])
    ref_tasks = [Task(work.reference_task, t, t.keys, f"reference: {t.kind} for {len(t.sims)} runs")
                 for t in budget_mod.reference_tasks(scenario, designs, kinds)]
    planned = budget_mod.reference_tasks(scenario, designs, budget_mod.needed_references(budget_mod.CONFIGS))
    progress.skip(len(planned) - len(ref_tasks), "reference")  # not needed by the resumed configurations
    refs = run_tasks(executor, ref_tasks, progress=progress, json_results=False)
    progress.skip(len(budget_mod.TASK_GROUPS) - len(groups), "budget")
    tasks = [Task(work.budget_task, light, (t.key,), f"budget: {', '.join(t.configs)}", shared=runs)
             for t in budget_mod.budget_tasks(scenario, designs, refs, groups) for light, runs in [t.split()]]
    found = run_tasks(executor, tasks, checkpoint=checkpoint, progress=progress, counts=counts)
    merged = {}
    for g in budget_mod.TASK_GROUPS:
        key = "budget/" + "+".join(g)
        merged.update(found[key] if key in found else stored[key])
    counts.resumed += len(budget_mod.TASK_GROUPS) - len(groups)
    return budget_mod.assemble(merged, controllers=list(designs), cases=[c.name for c in scenario.box.cases()],
                               integration_floor_rms_rad=scenario.validation.integration_floor_rms_rad)


def _folder_runs(scenario, designs, executor, progress) -> dict[RunKey, Trajectory]:
    """The twin (scenario's effects) and the reduced prediction for every controller and case."""
    cases = scenario.box.cases()
    tasks = [Task(work.twin_task, (scenario, d, case), (work.twin_key(name, case.name),),
                  f"trajectory: {name} on the twin at {case.name}") for name, d in designs.items() for case in cases]
    twins = run_tasks(executor, tasks, progress=progress, json_results=False)
    sims = [SimSpec(plant=scenario.plant, case=case, design=d, label=f"{name}/{case.name}")
            for name, d in designs.items() for case in cases]
    predictions = predict_batch(scenario=scenario, sims=sims, K_L_scale=scenario.validation.reduced_K_L_scale,
                                effects=scenario.effects)
    out: dict[RunKey, Trajectory] = {}
    for sim, pred in zip(sims, predictions):
        name, case = sim.label.split("/")
        twin = twins[work.twin_key(name, case)]
        if twin is not None:
            out[RunKey(name, "twin", case)] = twin
        if pred.ok:
            zero = 0.0 * pred.t  # the consistent reduced model has no backlash and no LuGre
            out[RunKey(name, "reduced", case)] = Trajectory(
                t=twin.t if twin is not None and twin.t.shape == pred.t.shape else pred.t,
                ref=zero + scenario.reference, theta_d=pred.theta_d, theta_l=pred.theta_l, omega_d=pred.omega_d,
                omega_l=pred.omega_l, tau=pred.tau, backlash_angle=zero, friction_d=zero, friction_l=zero)
    return out


@contextlib.contextmanager
def _no_empty_checkpoint(opened: list[Checkpoint]):
    """On failure, remove a checkpoint that holds no finished result: a refused scheduler or an
    interrupt before the first result leaves nothing to resume, so no ``.resume`` file either."""
    try:
        yield
    except BaseException:
        for checkpoint in opened:
            if checkpoint.appended == 0 and not checkpoint.loaded:
                checkpoint.remove()
        raise


def validate(scenario: Scenario, out: str | Path, *, executor: ExecutorKind | str = ExecutorKind.LOCAL,
             workers: int | None = None, scheduler: str | None = None,
             progress: Progress | None = None, designs: DesignSet) -> ValidationResult:
    """Validate ``scenario`` into the run folder ``out`` (module docstring).

    Parameters
    ----------
    scenario
        The scenario; ``scenario.validation`` holds the thresholds and the
        Monte Carlo settings (:func:`with_overrides` for ``--samples``/``--seed``/``--until-decided``).
    out
        The run folder (replaced if it is an earlier run folder).
    executor, workers, scheduler
        Where the tasks run (:func:`twin.process.executors.open_executor`).
    progress
        Progress display; silent by default.
    designs
        The design set to validate (:func:`twin.paper.design_set.resolve_designs`
        resolves it for a command; :func:`twin.design.design_set.hand_designs` makes
        the hand-weighted one). Validation never chooses designs itself.

    Returns
    -------
    ValidationResult
        ``exit_code`` 0 when every threshold holds, 1 otherwise.

    Raises
    ------
    ParameterError
        Bad input (exit code 2): the scenario, the designs, the executor, ``out``.
    """
    check_scenario(scenario)
    check_executor(executor, workers=workers, scheduler=scheduler)
    progress = progress or Progress(0, enabled=False)
    start = time.perf_counter()
    cases = scenario.box.cases()
    mc = scenario.validation.monte_carlo
    counts = SweepCounts()
    opened: list[Checkpoint] = []  # the run's checkpoint, once made
    with atomic_run_folder(out) as run, _no_empty_checkpoint(opened):
        run.write_scenario(scenario)
        design_set, designs = designs, dict(designs.designs)
        names = list(designs)
        payload = controllers_json(designs)
        run.write_bytes(CONTROLLERS_FILE, payload)
        checkpoint = Checkpoint.beside(run.final, fingerprint(scenario, payload))
        opened.append(checkpoint)
        stored = checkpoint.load(check=functools.partial(work.result_problem, controllers=names))
        if checkpoint.dropped:
            key, why = checkpoint.dropped[0]
            print(f"warning: {checkpoint.path}: {len(checkpoint.dropped)} unusable record(s) dropped and "
                  f"computed again (first: {key}: {why})", file=sys.stderr, flush=True)
        checkpoint.start(stored)
        if stored:
            progress.note(f"resuming from {checkpoint.path} ({len(stored)} results finished)")
        n_pairs = len(names) * len(cases)
        references = budget_mod.reference_tasks(scenario, designs, budget_mod.needed_references(budget_mod.CONFIGS))
        progress.total = (2 * n_pairs + len(references) + len(budget_mod.TASK_GROUPS)
                          + planned_chunks(scenario, designs))
        if mc.backend != DEFAULT_BACKEND:
            progress.note(f"Monte Carlo on the {mc.backend} backend: {backend_device(mc.backend)}")
        with open_executor(executor, workers=workers, scheduler=scheduler, preload=work.PRELOAD) as ex:
            consistency = _consistency(scenario, designs, ex, checkpoint=checkpoint, stored=stored,
                                       progress=progress, counts=counts)
            folder = _folder_runs(scenario, designs, ex, progress)
            verdicts = consistency_verdicts(consistency, scenario.validation.thresholds)
            budget_doc, mc_doc, statistics, question_doc = None, None, None, None
            if consistency.passed:
                budget_doc = _budget(scenario, designs, ex, checkpoint=checkpoint, stored=stored,
                                     progress=progress, counts=counts)
                th = scenario.validation.thresholds
                records, question_doc = run_samples(scenario, designs, ex, checkpoint=checkpoint, stored=stored,
                                                    progress=progress, counts=counts)
                summary = summarize(records, names)
                verdicts += mismatch_verdicts(budget=budget_doc, records=records, controllers=names, thresholds=th)
                verdicts += failure_verdicts(summary, names, th)
                if question_doc is not None:
                    verdicts += question_verdicts(question_doc, names)
                mc_doc = {"samples": len(records), "seed": mc.seed, "sampling": mc.sampling.value,
                          "backend": mc.backend, "summary": summary, "records": records}
                if records:
                    statistics = mismatch_statistics(records, names, threshold=th.mismatch_max_rad,
                                                     settings=scenario.validation.statistics,
                                                     sampling=mc.sampling.value)
            else:
                verdicts += not_run_verdicts(names, scenario.validation.thresholds, "the consistency check failed")
        code = exit_code(verdicts)
        document = {"format": FORMAT, "scenario": scenario.name, "design_set": design_set.to_dict(),
                    "controllers": names,
                    "cases": [c.name for c in cases], "passed": code == 0, "exit_code": code,
                    "not_run": sorted({v.check for v in verdicts if v.holds is None and not v.undecided}),
                    "undecided": sorted({v.check for v in verdicts if v.undecided}),
                    "thresholds": asdict(scenario.validation.thresholds),
                    "verdicts": [v.to_dict() for v in verdicts], "consistency": consistency.to_dict(),
                    "budget": budget_doc, "monte_carlo": mc_doc, "statistics": statistics,
                    "question": question_doc}
        run.write_json(VALIDATION_FILE, document)
        figures = {}
        if budget_doc is not None:
            run.write_figure(BUDGET_FIGURE, budget_png(budget_doc, names))
            figures["budget"] = f"{FIGURE_DIR}/{BUDGET_FIGURE}"
            if mc_doc["records"]:
                run.write_figure(MISMATCH_FIGURE, mismatch_png(mc_doc["records"], names,
                                                               limit=scenario.validation.thresholds.mismatch_max_rad,
                                                               statistics=statistics))
                run.write_figure(SAMPLES_FIGURE, samples_png(mc_doc["records"], names))
                figures["mismatch"] = f"{FIGURE_DIR}/{MISMATCH_FIGURE}"
                figures["samples"] = f"{FIGURE_DIR}/{SAMPLES_FIGURE}"
        metrics = {}
        for key, traj in folder.items():
            run.write_trajectory(traj, controller=key.controller, plant_kind=key.plant_kind, case=key.case)
            metrics[key] = trajectory_metrics(traj)
        run.write_metrics(metrics, design_set)
        run.write_text(REPORT_FILE, validation_report(scenario=scenario, document=document, figures=figures,
                                                      designs=design_set.report_section()))
        write_session(run.partial, title=run.final.name)
        final = run.final
    checkpoint.remove()
    return ValidationResult(path=final, exit_code=code, passed=code == 0, computed=counts.computed,
                            resumed=counts.resumed, seconds=time.perf_counter() - start, document=document)
