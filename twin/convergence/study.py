""":func:`run_study`: the ladder against the reference, the Monte Carlo verdict check, and the
step chosen per purpose (:func:`choose`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

from twin.convergence.accuracy import metric_changes, parting, pointwise
from twin.convergence.runs import StudySettings, TODAY, loop_sims, reference_runs, run_loops
from twin.scenario import Scenario
from twin.scenario.integration import Integrator

#: The Monte Carlo's step error budget: this fraction of the mismatch threshold.
MC_ERROR_FRACTION = 0.01
#: The full study's one measured time (minutes of work: `belt-twin bench` times ``--quick``, not this);
#: ``convergence --help`` and the README quote it from here.
FULL_STUDY_TIME = "about 40 min at a load of 10-19 (2026-12-15)"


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
    sims = loop_sims(scenario, designs, settings)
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
