"""The executor tasks of ``belt-twin validate``: module-level functions of one picklable payload.

Each returns ``{key: result}``; the keys are those :func:`twin.validation.run.validate`
gives the task (:class:`twin.engine.sweep.Task`). This module imports the
physics only (no Rerun, no matplotlib): it is what a worker process loads
(:data:`PRELOAD`, the list the validation's pool preloads).
"""

from __future__ import annotations

from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.validation import budget as budget_mod
from twin.validation.consistency import closed_loop_pair
from twin.validation.montecarlo import run_chunk


#: Modules the validation's forkserver imports once (:func:`twin.process.executors.open_executor`).
PRELOAD = ("twin.validation.tasks",)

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
        trajectory = run_closed_loop(scenario=scenario, design=design, plant_kind="twin", case=case)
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


def _outcome_problem(d) -> str | None:
    from twin.runs.metrics import StepMetrics
    from twin.validation.outcome import RunStatus

    if not isinstance(d, dict) or set(d) != {"status", "cause", "metrics"}:
        return "a run outcome is not {status, cause, metrics}"
    if d["status"] not in {s.value for s in RunStatus}:
        return f"unknown run status {d['status']!r}"
    if not (d["cause"] is None or isinstance(d["cause"], str)):
        return "a run outcome's cause is not text"
    if d["metrics"] is not None:
        try:
            StepMetrics.from_dict(d["metrics"])
        except Exception as err:  # noqa: BLE001 (any failure to read it back means: unusable)
            return f"a run outcome's metrics do not read back ({type(err).__name__})"
    return None


def result_problem(key: str, value, *, controllers) -> str | None:
    """Why the checkpointed ``value`` of ``key`` cannot be used; ``None`` when it can.

    The record must have the shape this module's tasks return for that key
    (a consistency pair of that controller and case; the budget cells of
    that group's configurations; the Monte Carlo sample of that index with
    every controller of ``controllers``), so that a damaged or foreign line
    is dropped and computed again instead of failing the run.
    """
    from twin.validation.consistency import PairResidual

    kind, _, rest = key.partition("/")
    names = set(controllers)
    if kind == "consistency":
        try:
            pair = PairResidual.from_dict(value)
        except Exception as err:  # noqa: BLE001
            return f"not a consistency pair ({type(err).__name__})"
        if f"{pair.controller}/{pair.case}" != rest:
            return "the pair of another controller or case"
        return None
    if kind == "budget":
        if not isinstance(value, dict) or set(value) != set(rest.split("+")):
            return "not the budget cells of its configurations"
        for config in value.values():
            if not (isinstance(config, dict) and set(config) == names
                    and all(isinstance(cases, dict) and cases for cases in config.values())):
                return "not {controller: {case: cell}} for every controller"
            for cases in config.values():
                for cell in cases.values():
                    if not isinstance(cell, dict) or "twin" not in cell:
                        return "a budget cell without its twin outcome"
                    problem = _outcome_problem(cell["twin"])
                    if problem:
                        return problem
        return None
    if kind == "mc":
        if not (isinstance(value, dict) and rest.isdigit() and value.get("index") == int(rest)
                and isinstance(value.get("controllers"), dict) and set(value["controllers"]) == names
                and isinstance(value.get("parameters"), dict)):
            return "not the Monte Carlo sample of that index for every controller"
        for per in value["controllers"].values():
            if not (isinstance(per, dict) and {"twin", "reference", "mismatch"} <= set(per)):
                return "a sample without its twin, reference and mismatch"
            problem = _outcome_problem(per["twin"]) or _outcome_problem(per["reference"])
            if problem:
                return problem
            if not (per["mismatch"] is None or isinstance(per["mismatch"], dict)):
                return "a sample's mismatch is not an object"
        return None
    return "a key no task writes"
