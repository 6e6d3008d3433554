"""The Monte Carlo sweep: every controller on the twin at perturbed plants, and the mismatch.

For each sample (:mod:`twin.validation.sampling`) and controller:

- the twin with the scenario's effects, in closed loop
  (:func:`~twin.engine.backends.run_batch` on the backend of
  ``[validation.monte_carlo] backend``) at the Monte Carlo's physics
  step and integrator (``[validation.monte_carlo]``, chosen by
  ``belt-twin convergence``; :meth:`Scenario.monte_carlo_scenario
  <twin.scenario.Scenario.monte_carlo_scenario>`), judged ok / not settled /
  unstable / diverged (:mod:`twin.validation.outcome`) with its step metrics;
- the reduced model's prediction at the same parameters: the linear model
  (:func:`~twin.engine.reduced_batch.predict_batch`, its ``K_L`` scaled by
  ``validation.reduced_K_L_scale``) driven by the same controller under the
  same loop (sampling, saturation, quantization), so that the mismatch is
  the plants' own (the budget's ``all_same_loop`` entry at the sample);
- the mismatch between the two (:class:`~twin.runs.mismatch.LoadAngleMismatch`).

The controller is the one designed on the nominal scenario, with the
nominal plant's LuGre curves in its observer: it does not know the sample.

:func:`run_chunk` does a chunk of samples in one batch (one executor task);
its result is plain JSON, one record per sample, a function of
``(scenario, designs, seed, index)`` only: the same whatever the chunking,
the executor or the number of workers. :func:`summarize` turns the records
into the distributions and the failure list of ``validation.json``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from controllers.design import Design
from twin.scenario import Scenario
from twin.engine.backends import run_batch
from twin.engine.batch import SimSpec
from twin.validation.outcome import RunStatus, judge, prediction_mismatch
from twin.engine.reduced_batch import predict_batch
from twin.validation.sampling import Sample, draw_sample

#: Quantiles of the distributions in ``validation.json``.
QUANTILES = (0.05, 0.5, 0.95)
#: Twin step metrics summarized per controller.
PERFORMANCE_KEYS = ("settling_time_s", "overshoot_pct", "steady_state_error_rad", "iae", "peak_torque_nm",
                    "limit_cycle_pp_rad")
#: Mismatch quantities summarized per controller.
MISMATCH_KEYS = ("rms_rad", "max_rad", "settling_time_diff_s", "steady_state_error_diff_rad",
                 "limit_cycle_pp_diff_rad")


@dataclass(frozen=True, eq=False)
class ChunkTask:
    """One executor task: the samples ``indices`` for every controller."""

    scenario: Scenario
    designs: Mapping[str, Design]
    indices: tuple[int, ...]


def sample_key(index: int) -> str:
    """The checkpoint key of sample ``index``."""
    return f"mc/{index}"


def chunk_sims(scenario: Scenario, designs: Mapping[str, Design],
               indices: Sequence[int]) -> tuple[list[Sample], list[SimSpec]]:
    """The samples ``indices`` and their runs, sample by sample, every design of ``designs`` in order.

    Common random numbers: each sample is drawn once and every design runs on
    that same plant and inertia case, so that two designs' mismatches differ by
    the designs and not by the draws.
    """
    samples = [draw_sample(scenario, i) for i in indices]
    sims = [SimSpec(plant=s.plant, case=s.case, design=design, label=f"{name}/{s.name}")
            for s in samples for name, design in designs.items()]
    return samples, sims


def run_chunk(task: ChunkTask) -> dict[str, dict]:
    """The records of ``task``'s samples, keyed by :func:`sample_key` (JSON-ready)."""
    sc = task.scenario.monte_carlo_scenario()  # the Monte Carlo's own physics step and integrator
    r = sc.reference
    samples, sims = chunk_sims(sc, task.designs, task.indices)
    twins = run_batch(scenario=sc, sims=sims, backend=sc.validation.monte_carlo.backend)
    predictions = predict_batch(scenario=sc, sims=sims, K_L_scale=sc.validation.reduced_K_L_scale,
                                effects=sc.effects)
    out: dict[str, dict] = {}
    j = 0
    for s in samples:
        per = {}
        for name in task.designs:
            twin, prediction = twins[j], predictions[j]
            j += 1
            t_out, p_out = judge(twin, reference=r), judge(prediction, reference=r)
            g = prediction_mismatch(twin, prediction, twin_outcome=t_out, prediction_outcome=p_out, reference=r)
            per[name] = {"twin": t_out.to_dict(), "reference": p_out.to_dict(),
                         "mismatch": None if g is None else g.to_dict()}
        out[sample_key(s.index)] = {"index": s.index, "name": s.name, "fault": s.fault,
                                    "parameters": s.parameters(), "controllers": per}
    return out


def chunk_tasks(scenario: Scenario, designs: Mapping[str, Design], indices: Sequence[int]) -> list[ChunkTask]:
    """``indices`` cut into tasks of ``validation.monte_carlo.chunk_size`` samples, in order."""
    size = scenario.validation.monte_carlo.chunk_size
    indices = list(indices)
    return [ChunkTask(scenario=scenario, designs=designs, indices=tuple(indices[i:i + size]))
            for i in range(0, len(indices), size)]


def _distribution(values: Sequence[float]) -> dict:
    if not values:
        return {"count": 0, "min": None, "max": None, "mean": None,
                **{f"q{round(q * 100):02d}": None for q in QUANTILES}}
    a = np.array(values, dtype=float)
    return {"count": int(a.size), "min": float(a.min()), "max": float(a.max()), "mean": float(a.mean()),
            **{f"q{round(q * 100):02d}": float(np.quantile(a, q)) for q in QUANTILES}}


def summarize(records: Sequence[dict], controllers: Sequence[str]) -> dict:
    """Per controller: status counts, distributions of twin performance and mismatch; the failures.

    ``failures`` lists every (sample, controller) whose twin run is not ``ok``,
    with the sample's parameters, the status and its cause. ``mismatch``
    distributions are over the samples with a mismatch (twin completed,
    prediction converging); ``unpredicted`` counts the others among the
    completed twin runs. Over no sample, ``failed`` and ``failed_fraction``
    are ``None`` (nothing was run), not 0.
    """
    per, failures = {}, []
    for name in controllers:
        statuses = {s.value: 0 for s in RunStatus}
        perf = {k: [] for k in PERFORMANCE_KEYS}
        mism = {k: [] for k in MISMATCH_KEYS}
        unpredicted = 0
        for rec in records:
            c = rec["controllers"][name]
            status = c["twin"]["status"]
            statuses[status] += 1
            if c["twin"]["metrics"] is not None:
                for k in PERFORMANCE_KEYS:
                    v = c["twin"]["metrics"][k]
                    if v is not None:
                        perf[k].append(v)
            if c["mismatch"] is not None:
                for k in MISMATCH_KEYS:
                    v = c["mismatch"][k]
                    if v is not None:
                        mism[k].append(v)
            elif status != RunStatus.DIVERGED.value:
                unpredicted += 1
            if status != RunStatus.OK.value:
                failures.append({"sample": rec["index"], "controller": name, "status": status,
                                 "cause": c["twin"]["cause"], "fault_injected": rec["fault"],
                                 "parameters": rec["parameters"]})
        n = len(records)
        failed = n - statuses[RunStatus.OK.value] if n else None  # of no sample: not run, not 0
        per[name] = {"samples": n, "statuses": statuses, "failed": failed,
                     "failed_fraction": failed / n if n else None, "unpredicted": unpredicted,
                     "performance": {k: _distribution(v) for k, v in perf.items()},
                     "mismatch": {k: _distribution(v) for k, v in mism.items()}}
    failures.sort(key=lambda f: (f["sample"], list(controllers).index(f["controller"])))
    return {"controllers": per, "failures": failures}


def worst_mismatch(records: Sequence[dict], name: str) -> float:
    """The largest ``max_rad`` mismatch of controller ``name`` (``inf`` if a completed twin run was unpredicted)."""
    worst = 0.0
    for rec in records:
        c = rec["controllers"][name]
        if c["mismatch"] is not None:
            worst = max(worst, c["mismatch"]["max_rad"])
        elif c["twin"]["status"] != RunStatus.DIVERGED.value:
            worst = math.inf
    return worst
