"""The executor tasks of ``belt-twin validate``: module-level functions of one picklable payload.

Each returns ``{key: result}``; the keys are those :func:`twin.validation.run.validate`
gives the task (:class:`twin.validation.sweep.Task`). This module imports the
physics only (no Rerun, no matplotlib): it is what a worker process loads
(:data:`twin.validation.executors.PRELOAD`).
"""

from __future__ import annotations

from twin.closed_loop import RunDiverged, run_closed_loop
from twin.validation import budget as budget_mod
from twin.validation.consistency import closed_loop_pair
from twin.validation.montecarlo import run_chunk


def pair_key(controller: str, case: str) -> str:
    return f"consistency/{controller}/{case}"


def twin_key(controller: str, case: str) -> str:
    return f"folder/{controller}/{case}"


def pair_task(payload) -> dict:
    """``(scenario, design, case)``: the consistency pair (:func:`~twin.validation.consistency.closed_loop_pair`)."""
    scenario, design, case = payload
    return {pair_key(design.name, case.name): closed_loop_pair(scenario=scenario, design=design, case=case).to_dict()}


def twin_task(payload) -> dict:
    """``(scenario, design, case)``: the twin's trajectory with the scenario's effects (``None``: diverged)."""
    scenario, design, case = payload
    try:
        trajectory = run_closed_loop(scenario=scenario, design=design, plant="twin", case=case)
    except RunDiverged:
        trajectory = None
    return {twin_key(design.name, case.name): trajectory}


def reference_task(task: budget_mod.ReferenceTask) -> dict:
    """A budget reference (:func:`twin.validation.budget.reference_task`)."""
    return budget_mod.reference_task(task)


def budget_task(task: budget_mod.BudgetTask, *references) -> dict:
    """A group of budget configurations (:func:`twin.validation.budget.budget_task`), under its key.

    ``references``: the reference runs sent apart (:meth:`~twin.validation.budget.BudgetTask.split`).
    """
    return {task.key: budget_mod.budget_task(task.joined(references) if references else task)}


def chunk_task(task) -> dict:
    """A chunk of Monte Carlo samples (:func:`twin.validation.montecarlo.run_chunk`)."""
    return run_chunk(task)
