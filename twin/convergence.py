"""The physics-step study: integrators x steps against a fine reference, error in encoder counts, cost.

:func:`run_study` (``belt-twin convergence``) runs the paper's closed loops
(every controller at the four vertices, vertex1 the paper's case, every effect on)
on the twin for every ``(integrator, step)`` of a ladder, twice: with exact
angles (``encoder_quantization`` off: the loop is then a smooth function of
the plant, and the runs converge pointwise) and as the scenario runs them
(quantized encoders, estimated velocities). Against a **reference** of the
same loops, fine enough that halving its step changes the exact-angle load
angle by less than ``halving_tolerance`` (1e-6 rad), it reports per
``(integrator, step)``:

- the max and RMS load-angle error of the exact-angle runs, in rad and in
  encoder counts, and where the max is (run and time);
- the changes of the step metrics (settling time, IAE, steady-state error,
  final angle) of both loops;
- the **sensitivity** of the quantized runs: a quantized loop with stick-slip
  is not pointwise convergent in the step (a one-count difference in a
  reading changes the torque, which changes when the load sticks), so for
  each run the first time it parts from the reference by more than one
  encoder count and the largest difference, and whether its metrics agree
  (IAE within 0.5 %, final angle and steady-state error within one count,
  settling within 2 ms);
- the cost: CPU seconds per simulated second of one run (the exact-angle
  batch of every run, controllers included, by ``time.process_time``);
- or that the step is refused (:mod:`twin.integration`) and why.

The reference. The twin's error is first order in the step for both
integrators, because the stop's contact force switches on with a jump at
each impact (a discontinuous right-hand side): halving an RK4 step from
2.5e-5 s to 3.1e-6 s halves the change each time (8.8e-6, 4.3e-6, 2.2e-6 rad,
robust_lq at vertex4, largest at the gap crossing t = 2.23 s), so a plain run
meeting 1e-6 rad would need about 4e-7 s (1.3e7 RK4 steps a run). The
reference is therefore the Richardson extrapolation ``R(h) = 2 y(h/2) - y(h)``
of RK4 runs, which cancels that first-order term: halving ``h`` from 2.5e-5 s
changes ``R`` by 1.9e-7 rad on the same run (the study measures it on every
run and halves further where needed).

Then it chooses a step per purpose (:func:`choose`):

- **reference runs and the mismatch budget**: the cheapest entry whose
  exact-angle max and RMS errors are no worse than today's
  (``implicitfast`` at 1e-4 s, measured in the same study);
- **the Monte Carlo**: the cheapest entry whose exact-angle max error is
  below 1 % of ``validation.thresholds.mismatch_max_rad`` and that flips no
  verdict (twin status; mismatch within the threshold) on a subset of Monte
  Carlo samples run at the scenario's reference step.

Everything lands in ``convergence.json`` and ``figures/convergence.png``
(error against cost, one curve per integrator).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from twin.errors import ParameterError, require_positive
from twin.integration import Integrator, integrator
from twin.scenario import Scenario
from twin.validation.batch import BatchRun, SimSpec, run_twin_batch
from twin.validation.outcome import judge

#: Today's step before this study (``implicitfast`` at 1e-4 s): the accuracy the reference runs must keep.
TODAY = (Integrator.IMPLICITFAST, 1e-4)
#: The default ladder: every step divides the 1 ms control period.
LADDER = tuple([(Integrator.IMPLICITFAST, h) for h in (2.5e-5, 5e-5, 1e-4, 2e-4, 2.5e-4, 5e-4)]
               + [(Integrator.RK4, h) for h in (1e-4, 2e-4, 2.5e-4, 5e-4, 1e-3)])
#: Metric agreement of the quantized runs (the issue's tolerances).
IAE_REL_TOL, SETTLING_TOL_S = 0.005, 2e-3
#: The Monte Carlo's step error budget: this fraction of the mismatch threshold.
MC_ERROR_FRACTION = 0.01


@dataclass(frozen=True)
class StudySettings:
    """What the study runs (defaults: the full study of the README)."""

    ladder: tuple[tuple[Integrator, float], ...] = LADDER
    reference_integrator: Integrator = Integrator.RK4
    reference_step: float = 2.5e-5  # s, of the extrapolated reference; halved until the criterion holds
    halving_tolerance: float = 1e-6  # rad, max change of the exact-angle load angle when halving
    max_halvings: int = 2
    controllers: tuple[str, ...] | None = None  # None: every design
    cases: tuple[str, ...] | None = None  # None: the four vertices (vertex1 is the paper's case)
    subset_samples: int = 6  # Monte Carlo samples of the verdict check
    threads: int = 1  # mujoco.batch threads (the cost is reported per thread)

    def __post_init__(self):
        require_positive("reference_step", self.reference_step)
        require_positive("halving_tolerance", self.halving_tolerance)
        object.__setattr__(self, "reference_integrator", integrator(self.reference_integrator,
                                                                    "reference_integrator"))
        object.__setattr__(self, "ladder", tuple((integrator(i, "ladder"), float(h)) for i, h in self.ladder))
        for i, h in self.ladder:
            require_positive(f"ladder[{i.value}]", h)
        for name in ("max_halvings", "subset_samples", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "threads" else 0):
                raise ParameterError(name, v, "a whole number >= " + ("1" if name == "threads" else "0"))


@dataclass(frozen=True, eq=False)
class LoopRuns:
    """The runs of one ``(integrator, step)`` for both loops, and the CPU time of the exact-angle batch."""

    exact: list[BatchRun] | None
    quantized: list[BatchRun] | None
    seconds: float
    refused: str | None = None


def _sims(scenario: Scenario, designs: Mapping, settings: StudySettings) -> list[SimSpec]:
    names = settings.controllers or tuple(designs)
    cases = [scenario.box.case(c) for c in settings.cases] if settings.cases else scenario.box.cases()
    return [SimSpec(plant=scenario.plant, case=c, design=designs[n], label=f"{n}/{c.name}")
            for n in names for c in cases]


def run_loops(scenario: Scenario, sims: Sequence[SimSpec], integ: Integrator, step: float, *,
              threads: int = 1, quantized: bool = True) -> LoopRuns:
    """Both loops of ``sims`` at ``(integ, step)`` (``refused`` holds the builder's refusal)."""
    try:
        sc = replace(scenario, physics_timestep=step, physics_integrator=integ)
    except ParameterError as err:
        return LoopRuns(None, None, 0.0, refused=str(err))
    exact_effects = replace(scenario.effects, encoder_quantization=False)
    t0 = time.process_time()  # CPU time (every thread): steadier than wall time on a shared machine
    try:
        exact = run_twin_batch(scenario=sc, sims=sims, effects=exact_effects, nthread=threads)
    except ParameterError as err:
        return LoopRuns(None, None, 0.0, refused=str(err))
    seconds = time.process_time() - t0
    quant = run_twin_batch(scenario=sc, sims=sims, effects=scenario.effects, nthread=threads) if quantized else None
    return LoopRuns(exact, quant, seconds)


def pointwise(runs: Sequence[BatchRun], reference: Sequence[BatchRun], resolution: float) -> dict:
    """Max and RMS load-angle difference over every run (rad, counts) and where the max is."""
    diffs = [np.abs(r.theta_l - f.theta_l) for r, f in zip(runs, reference)]
    if any(not np.all(np.isfinite(d)) for d in diffs):
        return {"diverged": True}
    worst = int(np.argmax([d.max() for d in diffs]))
    k = int(np.argmax(diffs[worst]))
    all_d = np.concatenate(diffs)
    mx, rms = float(all_d.max()), float(np.sqrt(np.mean(all_d**2)))
    return {"diverged": False, "max_rad": mx, "rms_rad": rms, "max_counts": mx / resolution,
            "rms_counts": rms / resolution, "max_at": {"run": runs[worst].label, "t": float(runs[worst].t[k])}}


def _metrics(run: BatchRun, r: float):
    return judge(run, reference=r).metrics


def metric_changes(runs: Sequence[BatchRun], reference: Sequence[BatchRun], *, r: float,
                   resolution: float) -> dict:
    """Largest changes of settling time, IAE, steady-state error and final angle; agreement per the tolerances."""
    settle, iae, sse, final, agree, unmatched = 0.0, 0.0, 0.0, 0.0, True, 0
    for run, ref in zip(runs, reference):
        a, b = _metrics(run, r), _metrics(ref, r)
        if a is None or b is None:
            return {"diverged": True}
        if (a.settling_time_s is None) != (b.settling_time_s is None):
            unmatched += 1
            agree = False
        elif a.settling_time_s is not None:
            settle = max(settle, abs(a.settling_time_s - b.settling_time_s))
        iae = max(iae, abs(a.iae - b.iae) / abs(b.iae))
        sse = max(sse, abs(a.steady_state_error_rad - b.steady_state_error_rad))
        final = max(final, abs(float(run.theta_l[-1] - ref.theta_l[-1])))
    agree = agree and settle <= SETTLING_TOL_S and iae <= IAE_REL_TOL and sse <= resolution and final <= resolution
    return {"diverged": False, "settling_time_s": settle, "iae_rel": iae, "steady_state_error_rad": sse,
            "steady_state_error_counts": sse / resolution, "final_angle_rad": final,
            "final_angle_counts": final / resolution, "settled_mismatch": unmatched, "within_tolerances": agree}


def parting(runs: Sequence[BatchRun], reference: Sequence[BatchRun], resolution: float) -> dict:
    """When and by how much the quantized runs part from the reference's (first difference > one count)."""
    per = []
    for run, ref in zip(runs, reference):
        d = np.abs(run.theta_l - ref.theta_l)
        if not np.all(np.isfinite(d)):
            per.append({"run": run.label, "diverged": True})
            continue
        over = np.flatnonzero(d > resolution)
        k = int(np.argmax(d))
        first = float(run.t[over[0]]) if over.size else None
        before = float(d[:over[0]].max()) if over.size and over[0] > 0 else (float(d.max()) if not over.size else 0.0)
        per.append({"run": run.label, "diverged": False, "parts_at_s": first, "max_before_parting_rad": before,
                    "max_rad": float(d[k]), "max_at_s": float(run.t[k])})
    finite = [p for p in per if not p["diverged"]]
    parted = [p for p in finite if p["parts_at_s"] is not None]
    return {"runs_parted": len(parted), "runs": len(per),
            "earliest_parting_s": min((p["parts_at_s"] for p in parted), default=None),
            "largest_rad": max((p["max_rad"] for p in finite), default=None),
            "largest_counts": max((p["max_rad"] for p in finite), default=0.0) / resolution,
            "per_run": per}


def _extrapolated(fine: Sequence[BatchRun], coarse: Sequence[BatchRun]) -> list[BatchRun]:
    """Richardson extrapolation ``2 y(h/2) - y(h)`` of the load angle (a first-order error cancelled)."""
    return [replace(f, theta_l=2.0 * f.theta_l - c.theta_l) for f, c in zip(fine, coarse)]


def reference_runs(scenario: Scenario, sims, settings: StudySettings, progress=None):
    """The reference loops and the halving record: ``(LoopRuns, [{"step", "halved", "change_rad"}], met)``.

    The exact-angle reference is the Richardson extrapolation ``R(h) = 2 y(h/2) - y(h)``
    of ``reference_integrator`` runs (module docstring: the twin's error is first
    order in the step); ``h`` starts at ``reference_step`` and is halved until
    halving it changes ``R`` by less than ``halving_tolerance`` (at most
    ``max_halvings`` times). The quantized reference is the plain run at the finest step.
    """
    h = settings.reference_step
    integ, threads = settings.reference_integrator, settings.threads

    def exact(step):
        loops = run_loops(scenario, sims, integ, step, threads=threads, quantized=False)
        if loops.refused:
            raise ParameterError("reference_step", settings.reference_step,
                                 f"a step the twin accepts ({loops.refused})")
        return loops.exact

    y_h, y_half = exact(h), exact(h / 2)
    R = _extrapolated(y_half, y_h)
    record, met = [], False
    for _ in range(settings.max_halvings + 1):
        y_quarter = exact(h / 4)
        R_half = _extrapolated(y_quarter, y_half)
        change = pointwise(R, R_half, scenario.plant.encoder_resolution)["max_rad"]
        record.append({"step": h, "halved": h / 2, "change_rad": change})
        if progress:
            progress.note(f"reference: {integ.value} extrapolated from {h:.4g} s, halving changes the load "
                          f"angle by {change:.3g} rad")
        h, y_half, R = h / 2, y_quarter, R_half
        if change < settings.halving_tolerance:
            met = True
            break
    quantized = run_loops(scenario, sims, integ, h / 2, threads=threads).quantized
    return LoopRuns(R, quantized, 0.0), record, met


def verdict_flips(scenario: Scenario, designs: Mapping, integ: Integrator, step: float, samples: int) -> dict:
    """Monte Carlo verdicts of ``samples`` samples at ``(integ, step)`` against the scenario's reference step."""
    from twin.validation.montecarlo import ChunkTask, run_chunk

    th = scenario.validation.thresholds.mismatch_max_rad

    def records(i, h):
        mc = replace(scenario.validation.monte_carlo, physics_timestep=h, physics_integrator=i, fault_samples=())
        sc = replace(scenario, validation=replace(scenario.validation, monte_carlo=mc))
        return run_chunk(ChunkTask(scenario=sc, designs=designs, indices=tuple(range(samples))))

    fine = records(scenario.physics_integrator, scenario.physics_timestep)
    coarse = records(integ, step)
    flips, worst = [], 0.0
    for key in fine:
        for name in designs:
            a, b = fine[key]["controllers"][name], coarse[key]["controllers"][name]
            va = (a["twin"]["status"], a["mismatch"] is not None and a["mismatch"]["max_rad"] <= th)
            vb = (b["twin"]["status"], b["mismatch"] is not None and b["mismatch"]["max_rad"] <= th)
            if a["mismatch"] and b["mismatch"]:
                worst = max(worst, abs(a["mismatch"]["max_rad"] - b["mismatch"]["max_rad"]))
            if va != vb:
                flips.append({"sample": key, "controller": name, "fine": list(va), "coarse": list(vb)})
    return {"samples": samples, "fine": {"integrator": scenario.physics_integrator.value,
                                         "step": scenario.physics_timestep},
            "flips": flips, "max_mismatch_change_rad": worst}


def _key(integ: Integrator, step: float) -> str:
    return f"{integ.value}@{step:.6g}"


def choose(entries: Sequence[dict], *, mismatch_threshold: float) -> dict:
    """The step per purpose from the study's entries (module docstring); ``None`` where none qualifies."""
    ok = [e for e in entries if e["refused"] is None and not e["exact"]["diverged"]]
    today = next((e for e in ok if (e["integrator"], e["step"]) == (TODAY[0].value, TODAY[1])), None)
    out = {}
    if today is not None:
        good = [e for e in ok if e["exact"]["max_rad"] <= today["exact"]["max_rad"]
                and e["exact"]["rms_rad"] <= today["exact"]["rms_rad"]]
        best = min(good, key=lambda e: e["cost_s_per_s"])
        out["reference_runs"] = {"integrator": best["integrator"], "step": best["step"],
                                 "criterion": "exact-angle max and RMS error no worse than implicitfast at 1e-4 s",
                                 "today": {"max_rad": today["exact"]["max_rad"], "rms_rad": today["exact"]["rms_rad"]},
                                 "error": {k: best["exact"][k] for k in ("max_rad", "rms_rad")},
                                 "cost_s_per_s": best["cost_s_per_s"]}
    limit = MC_ERROR_FRACTION * mismatch_threshold
    mc = sorted([e for e in ok if e["exact"]["max_rad"] < limit and e.get("verdicts") is not None
                 and not e["verdicts"]["flips"]], key=lambda e: e["cost_s_per_s"])
    out["monte_carlo"] = None if not mc else {
        "integrator": mc[0]["integrator"], "step": mc[0]["step"],
        "criterion": f"exact-angle max error < {limit:g} rad (1 % of mismatch_max_rad) and no verdict flipped",
        "error": {k: mc[0]["exact"][k] for k in ("max_rad", "rms_rad")}, "cost_s_per_s": mc[0]["cost_s_per_s"],
        "verdicts": {k: mc[0]["verdicts"][k] for k in ("samples", "fine", "max_mismatch_change_rad")}}
    return out


@dataclass(frozen=True)
class Study:
    """The study's document (``convergence.json``) and what it chose."""

    document: dict = field(repr=False)

    @property
    def choices(self) -> dict:
        return self.document["choices"]


def run_study(scenario: Scenario, designs: Mapping, settings: StudySettings | None = None,
              progress=None) -> Study:
    """Run the study (module docstring) and return its document."""
    settings = settings or StudySettings()
    sims = _sims(scenario, designs, settings)
    res, r, duration = scenario.plant.encoder_resolution, scenario.reference, scenario.duration
    ref, halving, met = reference_runs(scenario, sims, settings, progress)
    entries = []
    for integ, h in settings.ladder:
        loops = run_loops(scenario, sims, integ, h, threads=settings.threads)
        entry = {"key": _key(integ, h), "integrator": integ.value, "step": h, "refused": loops.refused}
        if loops.refused is None:
            entry.update(
                cost_s_per_s=loops.seconds / (len(sims) * duration),
                exact=pointwise(loops.exact, ref.exact, res),
                exact_metrics=metric_changes(loops.exact, ref.exact, r=r, resolution=res),
                quantized_metrics=metric_changes(loops.quantized, ref.quantized, r=r, resolution=res),
                quantized_sensitivity=parting(loops.quantized, ref.quantized, res))
        entries.append(entry)
        if progress:
            progress.note(f"{entry['key']}: " + (f"refused ({loops.refused})" if loops.refused else
                          f"max {entry['exact'].get('max_rad', math.nan):.3g} rad, "
                          f"{entry['cost_s_per_s'] * 1e3:.3g} ms per simulated s"))
    limit = MC_ERROR_FRACTION * scenario.validation.thresholds.mismatch_max_rad
    candidates = sorted([e for e in entries if e["refused"] is None and not e["exact"]["diverged"]
                         and e["exact"]["max_rad"] < limit], key=lambda e: e["cost_s_per_s"])
    for e in candidates:  # cheapest first, until one flips no verdict
        if settings.subset_samples == 0:
            break
        e["verdicts"] = verdict_flips(scenario, designs, Integrator(e["integrator"]), e["step"],
                                      settings.subset_samples)
        if progress:
            progress.note(f"{e['key']}: {len(e['verdicts']['flips'])} verdicts flipped in "
                          f"{settings.subset_samples} samples")
        if not e["verdicts"]["flips"]:
            break
    document = {
        "format": "belt-twin convergence 1", "scenario": scenario.name, "duration_s": duration,
        "runs": [s.label for s in sims], "encoder_resolution_rad": res,
        "reference": {"integrator": settings.reference_integrator.value, "step": halving[-1]["halved"],
                      "method": "Richardson extrapolation 2 y(h/2) - y(h) of the exact-angle runs at "
                                "step = h; quantized runs: the plain run at h/2",
                      "halving": halving, "halving_tolerance_rad": settings.halving_tolerance,
                      "criterion_met": met},
        "note": ("Quantized loops with stick-slip are not pointwise convergent in the step: their "
                 "entries report when and by how much they part from the reference and compare metrics."),
        "monte_carlo_error_limit_rad": limit,
        "entries": entries,
        "choices": choose(entries, mismatch_threshold=scenario.validation.thresholds.mismatch_max_rad),
    }
    return Study(document)
