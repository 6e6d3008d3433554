"""The mismatch budget: what each physical effect costs the reduced model's prediction.

Size: the table of entries and twin configurations, the batched tasks that run them and the
assembly of the budget document share that table; split, each part would import the others.

Starting from the consistent pair (:mod:`twin.validation.consistency`), each
effect of :class:`~twin.scenario.Effects` is switched on alone on the twin,
then all together; each entry is the load-angle mismatch
(:class:`~twin.runs.mismatch.LoadAngleMismatch`: RMS, maximum, settling-time,
steady-state-error and limit-cycle differences) between that twin and a
reference prediction, for every controller at the four
vertices. Every entry also carries its *residual*: the same mismatch with its
effect off, the level below which a contribution to the mismatch is not
measurable; and its *shift*: the twin with the effect on against the twin
with it off, the effect's own change of the load angle, free of that
residual (both twin runs share the integrator's error).

The reference is the designer's prediction: the reduced **linear** model
(no dead zone, no LuGre) under the **ideal loop** (controller at every
physics step, exact velocities, no saturation), whatever the entry; so a
loop effect (saturation, quantization, sampling) acts on the twin's loop
only, and its entry is what it costs that prediction. Two entries need
another base, because the twin cannot carry their effect alone:

``idler_inertia``
    A rigidly geared idler is exactly lumped into ``J_d*`` (the builder
    merges it: its inertia alone changes nothing). It matters as a body of
    its own inside the backlash: the entry is the slack hinge with the
    idler's inertia (impacts, free flight across the backlash) against the reduced
    model *with its dead zone*; off, the twin's backlash is the massless
    dead zone, which that reference reproduces.
``drive_belt_compliance``
    A compliant drive belt needs the idler as a body (the builder refuses a
    massless idler between two belts): on, the idler has its inertia and the
    drive belt its stiffness; off, the idler's inertia alone (merged, the
    consistent twin again).

``all`` switches every effect on (:class:`~twin.scenario.Effects` defaults,
whatever the scenario's own effects); two more entries compare the same
twin under the same loop (sampled, saturated, quantized) with the reduced
model, so that only the plants differ: ``all_same_loop`` with the linear
model (the Monte Carlo's mismatch, and the ``mismatch.max`` threshold), and
``all_vs_nonlinear_reduced`` with the reduced model carrying the scenario's
own nonlinearities (``scenario.reduced``: dead zone, LuGre), what
``belt-twin reproduce`` compares. The dominant effect of a controller is
the single-effect entry with the largest RMS mismatch averaged over the cases.

The references are computed first (:func:`reference_tasks`: the linear
prediction batched, the scalar reduced-model runs one task each), then the
twin configurations, over controllers x cases (:func:`budget_task`, one
executor task per group of :data:`TASK_GROUPS`); within a task, the
configurations that share the loop run in one
:func:`~twin.engine.batch.run_twin_batch` (:func:`run_configs`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from controllers.design import Design
from twin.engine.loop import LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.scenario import Effects, LuGreMode, ReducedOptions, Scenario
from twin.engine.backends import completed_run, run_batch
from twin.engine.batch import BatchRun, Failure, SimSpec
from twin.validation.outcome import judge, prediction_mismatch, subsample
from twin.engine.reduced_batch import predict_batch, reduced_plant

LINEAR, LINEAR_LOOP, DEAD_ZONE, NONLINEAR = "linear", "linear_same_loop", "dead_zone", "nonlinear"
REFERENCES = {
    LINEAR: "reduced linear model, ideal loop",
    LINEAR_LOOP: "reduced linear model, the same loop as the twin",
    DEAD_ZONE: "reduced linear model with the dead zone, ideal loop",
    NONLINEAR: "reduced model with the scenario's nonlinearities, the same loop as the twin",
}


def _on(*names: str) -> Effects:
    return replace(Effects.none(), **{n: True for n in names})


#: Twin configurations by name: the effects each is built and run with.
CONFIGS: dict[str, Effects] = {
    "none": Effects.none(),
    "idler_inertia": _on("idler_inertia"),
    "physical_backlash": _on("physical_backlash"),
    "backlash_with_idler": _on("physical_backlash", "idler_inertia"),
    "drive_belt_compliance": _on("idler_inertia", "drive_belt_compliance"),
    "belt_damping": _on("belt_damping"),
    "lugre": _on("lugre"),
    "torque_saturation": _on("torque_saturation"),
    "encoder_quantization": _on("encoder_quantization"),
    "sampling": _on("sampling"),
    "all": Effects(),
}


@dataclass(frozen=True)
class BudgetEntry:
    """One row of the budget: the twin configuration with the effect on, the one with it off, the reference."""

    name: str
    label: str
    on: str  # CONFIGS key
    off: str | None  # CONFIGS key of the residual, None: no residual
    reference: str  # LINEAR, DEAD_ZONE or NONLINEAR
    single: bool  # one effect (ranked for the dominant effect)


ENTRIES = (
    BudgetEntry("idler_inertia", "idler inertia (its own body inside the backlash)", "backlash_with_idler",
                "physical_backlash", DEAD_ZONE, True),
    BudgetEntry("drive_belt_compliance", "drive belt compliance (idler between two belts)",
                "drive_belt_compliance", "idler_inertia", LINEAR, True),
    BudgetEntry("belt_damping", "load belt damping c_12", "belt_damping", "none", LINEAR, True),
    BudgetEntry("physical_backlash", "backlash (the lost motion as a dead zone)", "physical_backlash", "none",
                LINEAR, True),
    BudgetEntry("lugre", "nonlinear LuGre friction with Stribeck", "lugre", "none", LINEAR, True),
    BudgetEntry("torque_saturation", "torque saturation", "torque_saturation", "none", LINEAR, True),
    BudgetEntry("encoder_quantization", "encoder quantization and velocity estimation",
                "encoder_quantization", "none", LINEAR, True),
    BudgetEntry("sampling", "sampled controller (zero-order hold)", "sampling", "none", LINEAR, True),
    BudgetEntry("all", "all effects together", "all", "none", LINEAR, False),
    BudgetEntry("all_same_loop", "all effects, against the reduced linear model under the same loop",
                "all", None, LINEAR_LOOP, False),
    BudgetEntry("all_vs_nonlinear_reduced", "all effects, against the reduced model's nonlinearities",
                "all", None, NONLINEAR, False),
)

#: Executor tasks: twin configurations run together (an entry's off configuration is in the task of
#: its on configuration, or is ``none``, whose runs every task is given). Within a task, the
#: configurations that share the loop are stepped in one loop (:func:`run_configs`): the ideal loop
#: runs the controller at every physics step, so a loop's Python cost is per step, not per run.
#: Two tasks of about equal cost (one per core of a 2-core machine) besides ``none``'s, which costs nothing.
TASK_GROUPS = (("none",), ("idler_inertia", "drive_belt_compliance", "physical_backlash", "backlash_with_idler",
                           "sampling"),
               ("belt_damping", "lugre", "torque_saturation", "encoder_quantization", "all"))
BASE = "none"  # the configuration whose twin runs are made once and handed to every task
TWIN_BASE = "twin_base"  # the reference-stage key of those runs


def _needs() -> dict[str, set[str]]:
    """Which references each configuration is compared with."""
    needs: dict[str, set[str]] = {name: set() for name in CONFIGS}
    for e in ENTRIES:
        needs[e.on].add(e.reference)
        if e.off is not None:
            needs[e.off].add(e.reference)
    return needs


def budget_sims(scenario: Scenario, designs: Mapping[str, Design]) -> list[SimSpec]:
    """Every controller at every case of the box, at the nominal plant (labels ``controller/case``)."""
    return [SimSpec(plant=scenario.plant, case=case, design=design, label=f"{name}/{case.name}")
            for name, design in designs.items() for case in scenario.box.cases()]


def needed_references(configs) -> set[str]:
    """The reference kinds (and the base twin runs) the twin configurations ``configs`` need."""
    needs = _needs()
    kinds = set().union(*(needs[c] for c in configs)) if configs else set()
    if configs:
        kinds.add(TWIN_BASE)  # the effect-off twin of most entries, and the none configuration itself
    return kinds


@dataclass(frozen=True, eq=False)
class ReferenceTask:
    """One executor task: a reference prediction, for every sim (``linear``) or one sim (the others)."""

    scenario: Scenario
    kind: str
    sims: tuple[SimSpec, ...]

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(f"reference/{self.kind}/{s.label}" for s in self.sims)


def reference_tasks(scenario: Scenario, designs: Mapping[str, Design], kinds: set[str]) -> list[ReferenceTask]:
    """The reference predictions of ``kinds``: the linear one batched, the scalar ones one per sim."""
    sims = tuple(budget_sims(scenario, designs))
    tasks = [ReferenceTask(scenario, kind, sims) for kind in (LINEAR, LINEAR_LOOP) if kind in kinds]
    tasks += [ReferenceTask(scenario, TWIN_BASE, sims)] if TWIN_BASE in kinds else []
    tasks += [ReferenceTask(scenario, kind, (s,)) for kind in (DEAD_ZONE, NONLINEAR) if kind in kinds for s in sims]
    return tasks


def _scalar_reference(scenario: Scenario, sim: SimSpec, options: ReducedOptions, effects: Effects) -> BatchRun:
    """The reduced model with ``options`` through :func:`run_closed_loop`."""
    sc = replace(scenario, reduced=options, plant=reduced_plant(sim.plant, scenario.validation.reduced_K_L_scale))
    try:
        return completed_run(run_closed_loop(scenario=sc, design=sim.design, plant_kind="reduced", case=sim.case,
                                               effects=effects), sim.label)
    except RunDiverged as err:
        empty = np.empty(0)
        return BatchRun(label=sim.label, t=empty, theta_d=empty, theta_l=empty, omega_d=empty, omega_l=empty,
                        tau=empty, failure=Failure(err.time, err.cause))


def reference_task(task: ReferenceTask) -> dict[str, BatchRun]:
    """The runs of ``task`` by key (at every physics step for the ideal-loop references)."""
    sc = task.scenario
    if task.kind == LINEAR:
        runs = predict_batch(scenario=sc, sims=task.sims, K_L_scale=sc.validation.reduced_K_L_scale,
                             record_every=1)
    elif task.kind == LINEAR_LOOP:
        runs = predict_batch(scenario=sc, sims=task.sims, K_L_scale=sc.validation.reduced_K_L_scale,
                             effects=CONFIGS["all"])
    elif task.kind == TWIN_BASE:
        runs = run_batch(scenario=sc, sims=task.sims, effects=CONFIGS[BASE])
    elif task.kind == DEAD_ZONE:
        runs = [_scalar_reference(sc, s, ReducedOptions(dead_zone=True, lugre=LuGreMode.OFF), Effects.none())
                for s in task.sims]
    else:
        runs = [_scalar_reference(sc, s, sc.reduced, CONFIGS["all"]) for s in task.sims]
    return dict(zip(task.keys, runs))


@dataclass(frozen=True, eq=False)
class BudgetTask:
    """One executor task: a group of twin configurations for every controller and case.

    ``references`` holds, per reference kind the group needs, the reference
    runs in the order of :func:`budget_sims`; every task of one budget shares
    the same list object per kind (:func:`budget_tasks`), so that an executor
    can send each list once (:meth:`split`).
    """

    scenario: Scenario
    designs: Mapping[str, Design]
    configs: tuple[str, ...]
    references: Mapping[str, Sequence[BatchRun]]

    @property
    def key(self) -> str:
        return "budget/" + "+".join(self.configs)

    def split(self) -> tuple["BudgetTask", tuple[Sequence[BatchRun], ...]]:
        """The task without its reference runs (their kinds kept), and the runs: sent apart."""
        return replace(self, references=dict.fromkeys(self.references)), tuple(self.references.values())

    def joined(self, runs: Sequence[Sequence[BatchRun]]) -> "BudgetTask":
        """Inverse of :meth:`split`."""
        return replace(self, references=dict(zip(self.references, runs)))


def _stride(scenario: Scenario, effects: Effects, kind: str) -> int:
    """Rows of the reference between two twin instants (the ideal-loop references are at every step)."""
    if kind in (NONLINEAR, LINEAR_LOOP):  # under the twin's own loop
        return 1
    return LoopSettings.from_scenario(scenario, effects).substeps


def _shift_of(config: str) -> str | None:
    """The off configuration of the entry whose on configuration is ``config`` (its shift's base)."""
    offs = {e.off for e in ENTRIES if e.on == config and e.off is not None}
    return offs.pop() if offs else None


def run_configs(scenario: Scenario, sims: Sequence[SimSpec], configs: Sequence[str]) -> dict[str, list[BatchRun]]:
    """The twin runs of every configuration of ``configs`` for ``sims``; those that share the loop in one
    :func:`~twin.engine.batch.run_twin_batch` (bit for bit the runs of one configuration alone)."""
    by_loop: dict[tuple, list[str]] = {}
    for config in configs:
        loop = LoopSettings.from_scenario(scenario, CONFIGS[config])
        by_loop.setdefault((loop.substeps, loop.encoder_resolution), []).append(config)
    out: dict[str, list[BatchRun]] = {}
    for together in by_loop.values():
        runs = run_batch(scenario=scenario, sims=[s for _ in together for s in sims],
                              effects=[CONFIGS[c] for c in together for _ in sims])
        for j, config in enumerate(together):
            out[config] = runs[j * len(sims):(j + 1) * len(sims)]
    return out


def budget_task(task: BudgetTask) -> dict:
    """Run ``task``'s twin configurations and compare each with the references it needs.

    Returns
    -------
    dict
        ``{config: {controller: {case: cell}}}`` (JSON-ready), a cell holding the
        twin's outcome (``twin``), per reference kind the reference's outcome and
        the mismatch (``{"reference": ..., "mismatch": LoadAngleMismatch dict or None}``), and
        ``shift``: the mismatch between this twin and the twin of the entry's off
        configuration (``None`` where there is none).
    """
    sc = task.scenario
    r = sc.reference
    sims = budget_sims(sc, task.designs)
    needs = _needs()
    refs = task.references
    ref_outcomes = {k: [judge(run, reference=r) for run in runs] for k, runs in refs.items()}
    twins_of = {BASE: refs[TWIN_BASE]}
    twins_of.update(run_configs(sc, sims, [c for c in task.configs if c not in twins_of]))
    out: dict = {}
    for config in task.configs:
        effects = CONFIGS[config]
        twins = twins_of[config]
        base = _shift_of(config)
        block: dict = {}
        for i, (sim, twin) in enumerate(zip(sims, twins)):
            outcome = judge(twin, reference=r)
            cell = {"twin": outcome.to_dict()}
            for kind in sorted(needs[config]):
                ref, ref_outcome = refs[kind][i], ref_outcomes[kind][i]
                g = None
                if outcome.completed and ref_outcome.completed:  # the mismatch is None for an unstable reference
                    g = prediction_mismatch(twin, subsample(ref, _stride(sc, effects, kind)),
                                            twin_outcome=outcome, prediction_outcome=ref_outcome, reference=r)
                cell[kind] = {"reference": ref_outcome.to_dict(), "mismatch": None if g is None else g.to_dict()}
            shift = None
            if base is not None:
                off = twins_of[base][i]
                every = (LoopSettings.from_scenario(sc, effects).substeps
                         // LoopSettings.from_scenario(sc, CONFIGS[base]).substeps)
                off_outcome = judge(off, reference=r)
                if outcome.completed and off_outcome.completed:
                    shift = prediction_mismatch(twin, subsample(off, every), twin_outcome=outcome,
                                                prediction_outcome=off_outcome, reference=r)
            cell["shift"] = None if shift is None else shift.to_dict()
            controller, case = sim.label.split("/")
            block.setdefault(controller, {})[case] = cell
        out[config] = block
    return out


def budget_tasks(scenario: Scenario, designs: Mapping[str, Design],
                 references: Mapping[str, BatchRun], groups=TASK_GROUPS) -> list[BudgetTask]:
    """The executor tasks of the budget for ``groups`` of configurations, in a fixed order.

    ``references`` maps the keys of :func:`reference_tasks` to their runs.
    """
    labels = [s.label for s in budget_sims(scenario, designs)]
    kinds = sorted(set().union(*(needed_references(g) for g in groups))) if groups else []
    by_kind = {kind: [references[f"reference/{kind}/{label}"] for label in labels] for kind in kinds}
    return [BudgetTask(scenario=scenario, designs=designs, configs=group,
                       references={kind: by_kind[kind] for kind in sorted(needed_references(group))})
            for group in groups]


def compute_budget(scenario: Scenario, designs: Mapping[str, Design]) -> dict:
    """The whole budget in the calling process (:func:`assemble` of every task's result)."""
    refs = {}
    for task in reference_tasks(scenario, designs, needed_references(CONFIGS)):
        refs.update(reference_task(task))
    merged = {}
    for task in budget_tasks(scenario, designs, refs):
        merged.update(budget_task(task))
    return assemble(merged, controllers=list(designs), cases=[c.name for c in scenario.box.cases()],
                    integration_floor_rms_rad=scenario.validation.integration_floor_rms_rad)


# --------------------------------------------------------------------------- assembly


def _cell(results: Mapping[str, dict], config: str, controller: str, case: str) -> dict:
    return results[config][controller][case]


def entry_value(results: Mapping[str, dict], config: str | None, controller: str, case: str,
                kind: str) -> dict:
    """The mismatch (or why there is none) of ``config`` against the reference ``kind``.

    A cell checkpointed before the key's rename holds it as ``gap``.
    """
    if config is None:
        return {"mismatch": None, "why": "no residual for this entry"}
    cell = _cell(results, config, controller, case)
    ref = cell[kind]
    mismatch = ref["mismatch"] if "mismatch" in ref else ref.get("gap")
    if mismatch is not None:
        return {"mismatch": mismatch, "why": None}
    if cell["twin"]["status"] == "diverged":
        return {"mismatch": None, "why": f"twin diverged: {cell['twin']['cause']}"}
    return {"mismatch": None, "why": f"reference {ref['reference']['status']}: {ref['reference']['cause']}"}


def assemble(results: Mapping[str, dict], *, controllers: Sequence[str], cases: Sequence[str],
             integration_floor_rms_rad: float | None = None) -> dict:
    """The ``budget`` section of ``validation.json`` from the merged task results.

    ``entries``: one object per :data:`ENTRIES` row with, per controller and
    case, the mismatch with the effect on (``on``) and off (``residual``), the
    twin's own change when the effect is switched on (``shift``: twin on
    minus twin off, free of the consistency residual) and the twin's status
    with the effect on; ``mean_rms_rad``: per entry and
    controller, the RMS mismatch averaged over the cases that have one;
    ``dominant``: per controller, the single effect with the largest mean RMS;
    ``above_integration_floor`` (per entry and controller): whether the
    effect's own change (its mean RMS ``shift``, else its mean RMS mismatch) is above
    ``integration_floor_rms_rad``, the RMS load-angle error of the physics step
    itself against a fine reference (``belt-twin convergence``): an entry at
    or below it is not resolved by the step (``None``: no floor given).
    """
    entries, mean_rms = [], {}
    for e in ENTRIES:
        per: dict = {}
        for c in controllers:
            per[c] = {}
            for case in cases:
                on = entry_value(results, e.on, c, case, e.reference)
                off = entry_value(results, e.off, c, case, e.reference)
                shift = _cell(results, e.on, c, case)["shift"] if e.off is not None else None
                per[c][case] = {"on": on["mismatch"], "on_unavailable": on["why"], "residual": off["mismatch"],
                                "shift": shift, "twin_status": _cell(results, e.on, c, case)["twin"]["status"]}
            rms = [v["on"]["rms_rad"] for v in per[c].values() if v["on"] is not None]
            mean_rms.setdefault(e.name, {})[c] = sum(rms) / len(rms) if rms else None
        above = {}
        for c in controllers:
            shifts = [v["shift"]["rms_rad"] for v in per[c].values() if v["shift"] is not None]
            own = sum(shifts) / len(shifts) if shifts else mean_rms[e.name][c]
            above[c] = None if integration_floor_rms_rad is None or own is None else own > integration_floor_rms_rad
        entries.append({"name": e.name, "label": e.label, "twin_effects": e.on, "residual_effects": e.off,
                        "reference": e.reference, "reference_label": REFERENCES[e.reference],
                        "results": per, "above_integration_floor": above})
    dominant = {}
    for c in controllers:
        ranked = [(mean_rms[e.name][c], e.name) for e in ENTRIES if e.single and mean_rms[e.name][c] is not None]
        dominant[c] = max(ranked)[1] if ranked else None
    return {"entries": entries, "mean_rms_rad": mean_rms, "dominant": dominant,
            "integration_floor_rms_rad": integration_floor_rms_rad,
            "configs": {name: {k: v for k, v in vars(eff).items()} for name, eff in CONFIGS.items()}}
