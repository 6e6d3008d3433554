"""The study's runs: its settings and ladder, both loops of every run at one
``(integrator, step)``, and the reference (Richardson-extrapolated RK4, halved until it holds).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from twin.convergence.accuracy import pointwise
from twin.errors import ParameterError, require_positive
from twin.process.cores import WORKERS_PER_CORE, cores, max_workers
from twin.scenario import Scenario
from twin.scenario.integration import Integrator, integrator
from twin.scenario.validation_settings import MAX_SAMPLES
from twin.engine.backends import run_batch
from twin.engine.batch import BatchRun, SimSpec

#: Today's step before this study (``implicitfast`` at 1e-4 s): the accuracy the reference runs must keep.
TODAY = (Integrator.IMPLICITFAST, 1e-4)
#: The default ladder: every step divides the 1 ms control period.
LADDER = tuple([(Integrator.IMPLICITFAST, h) for h in (2.5e-5, 5e-5, 1e-4, 2e-4, 2.5e-4, 5e-4)]
               + [(Integrator.RK4, h) for h in (1e-4, 2e-4, 2.5e-4, 5e-4, 1e-3)])


@dataclass(frozen=True)
class StudySettings:
    """What the study runs (defaults: the full study of docs/physics-step.md)."""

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
        # bounded before any work: threads like worker processes, the verdict check like the Monte Carlo
        if self.threads > max_workers():
            raise ParameterError("threads", self.threads, f"at most {max_workers()} threads "
                                                          f"({WORKERS_PER_CORE} x the {cores()} usable cores)")
        if self.subset_samples > MAX_SAMPLES:
            raise ParameterError("subset_samples", self.subset_samples, f"at most {MAX_SAMPLES} samples")


@dataclass(frozen=True, eq=False)
class LoopRuns:
    """The runs of one ``(integrator, step)`` for both loops, and the CPU time of the exact-angle batch."""

    exact: list[BatchRun] | None
    quantized: list[BatchRun] | None
    seconds: float
    refused: str | None = None


def loop_sims(scenario: Scenario, designs: Mapping, settings: StudySettings) -> list[SimSpec]:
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
        exact = run_batch(scenario=sc, sims=sims, effects=exact_effects, nthread=threads)
    except ParameterError as err:
        return LoopRuns(None, None, 0.0, refused=str(err))
    seconds = time.process_time() - t0
    quant = run_batch(scenario=sc, sims=sims, effects=scenario.effects, nthread=threads) if quantized else None
    return LoopRuns(exact, quant, seconds)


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
