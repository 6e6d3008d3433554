"""The ``[validation]`` section of a scenario: thresholds, Monte Carlo settings, the reduced model's K_L.

Plain frozen dataclasses (no heavy imports: :mod:`twin.scenario` imports this
module), saved with every scenario and read back from TOML::

    [validation]
    reduced_K_L_scale = 1.0
    integration_floor_rms_rad = 2.2e-05

    [validation.thresholds]
    linearization_rel_error = 0.01
    consistency_mismatch_rad = 0.001
    mismatch_max_rad = 0.1
    failed_fraction = 0.0

    [validation.monte_carlo]
    samples = 100
    seed = 0
    backlash_pct = 20.0
    friction_pct = 20.0
    stiffness_pct = 10.0
    chunk_size = 16
    fault_samples = []
    fault_K_L_scale = 1000000.0
    physics_timestep = 0.0002
    physics_integrator = "implicitfast"
    sampling = "random"
    backend = "mujoco-batch"

    [validation.statistics]
    confidence = 0.95
    quantiles = [0.5, 0.95, 0.99]
    sensitivity_bins = 10

    [validation.question]
    stop_when_decided = false
    metric = "max_rad"
    exceedance_limit = 0.01
    batch_samples = 128
    max_samples = 1024

Why the defaults are what they are:

``linearization_rel_error = 0.01``
    The twin's one-step map is MuJoCo's ``implicitfast`` integrator, not the
    exact flow, and ``mjd_transitionFD`` differentiates by finite differences:
    the continuous matrices it implies agree with the analytic ones to about
    1e-3 at 1e-4 s (measured: docs/validation.md). 1 % is ten
    times that floor and ten times below the error of a 10 % wrong K_L.
``consistency_mismatch_rad = 1e-3``
    About 2.5 encoder counts (16000 counts/rev: 3.9e-4 rad); the consistent
    pair's closed-loop mismatch is ~1e-4 rad (integrator error on the belt mode).
``mismatch_max_rad = 0.1``
    The largest load-angle mismatch between the twin (every effect on) and the
    reduced model's prediction that still counts as "the design model predicts
    the plant": 6 % of the paper's pi/2 step, about five backlash half-widths alpha.
``failed_fraction = 0.0``
    A CI gate: no Monte Carlo sample may fail (diverge, be unstable, or not
    settle) on the twin.
``backlash_pct = 20``, ``friction_pct = 20``, ``stiffness_pct = 10``
    Half-widths of the uniform perturbations, in percent of the nominal value:
    backlash and friction are the least known numbers (paper: one measured
    backlash; LuGre levels assumed), belt stiffness is an ECP catalogue value.
``physics_timestep = 2e-4``, ``physics_integrator = "implicitfast"``
    The Monte Carlo's own physics step, coarser than the reference runs'
    (``Scenario.physics_timestep``): chosen by ``belt-twin convergence``,
    where its largest load-angle error against the fine reference stays
    below 1 % of ``mismatch_max_rad`` and it flips no sample's verdict on a
    subset run at the fine step (docs/physics-step.md).
``sampling = "random"``
    Each sample from its own random stream; ``"sobol"`` draws the samples'
    uniforms from one scrambled Sobol' sequence instead (:mod:`twin.validation.sampling`).
``backend = "mujoco-batch"``
    The engine backend that steps the Monte Carlo's runs (``belt-twin validate
    --backend``): ``mujoco-batch``, MuJoCo in C on the CPU; ``warp``, MuJoCo
    Warp on a GPU (the ``gpu`` extra; docs/validation.md). The name is checked
    against the engine's registry when the validation starts.
``confidence = 0.95``, ``quantiles = [0.5, 0.95, 0.99]``
    The Monte Carlo's statistics (:mod:`twin.validation.statistics`): the
    exceedance probability's interval and the quantiles' intervals at 95 %, the
    median and the upper tail a threshold is about.
``sensitivity_bins = 10``
    Bins of the first-order sensitivity index (the binned conditional variance):
    with 10 bins its bias is about 1 % of the index for a smooth influence and,
    at 100 samples, each bin still holds 10 (fewer bins when a bin would hold
    fewer than 5 samples).
``stop_when_decided = false``, ``metric = "max_rad"``, ``exceedance_limit = 0.01``
    The question the Monte Carlo can stop on (``belt-twin validate --until-decided``,
    :mod:`twin.validation.question`): is ``P(max mismatch > mismatch_max_rad)``
    below 1 %? Off by default: ``samples`` is then a fixed sample.
``batch_samples = 128``, ``max_samples = 1024``
    The batch schedule: the question is checked after every 128 samples, at
    most 8 times (the union bound spends ``(1 - confidence) / 8`` on each look).
    With no exceedance, 1 % at 95 % is decided after 512 samples: the first
    look where ``1 - (0.05 / 8)**(1 / n) < 0.01``; powers of two suit
    ``sampling = "sobol"``.
``fault_K_L_scale = 1e6``
    The fault injected into the samples listed in ``fault_samples``: their
    load belt is made a million times stiffer, far beyond what the 1e-4 s
    physics step can integrate (``h sqrt(K_L / J) >> 2``), so their twin runs
    diverge. This is the documented way to exercise the failure path (the
    failed sample is listed with its parameters and the sweep goes on).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from twin.errors import ParameterError, require_finite, require_positive
from twin.scenario.integration import Integrator, integrator


def _require_fraction(name: str, value: float) -> None:
    require_finite(name, value)
    if not 0.0 <= value <= 1.0:
        raise ParameterError(name, value, "a fraction in [0, 1]")


def _require_percent(name: str, value: float) -> None:
    require_finite(name, value)
    if not 0.0 <= value < 100.0:
        raise ParameterError(name, value, "a percentage in [0, 100) (a perturbed value stays > 0)")


def _require_count(name: str, value: int, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ParameterError(name, value, f"a whole number >= {low}")


@dataclass(frozen=True)
class Thresholds:
    """Limits of the validation verdicts (module docstring: why these defaults)."""

    RENAMED_KEYS = {"consistency_gap_rad": "consistency_mismatch_rad"}  # settings files of earlier versions

    linearization_rel_error: float = 0.01  # consistency: relative error of the twin's A, B2, belt mode
    consistency_mismatch_rad: float = 1e-3  # consistency: max |theta_l twin - reduced| in closed loop
    mismatch_max_rad: float = 0.1  # max |theta_l twin - reduced| with every effect on
    failed_fraction: float = 0.0  # failed Monte Carlo samples per controller, fraction

    def __post_init__(self):
        require_positive("linearization_rel_error", self.linearization_rel_error)
        require_positive("consistency_mismatch_rad", self.consistency_mismatch_rad)
        require_positive("mismatch_max_rad", self.mismatch_max_rad)
        _require_fraction("failed_fraction", self.failed_fraction)


#: Most Monte Carlo samples one validation runs: every sample's record is held in memory (about
#: 6.5 kB each, 3 kB of validation.json; measured on a 40-sample run), so at most about 0.65 GB.
MAX_SAMPLES = 100_000


class Sampling(enum.StrEnum):
    """How the Monte Carlo's uniforms are drawn (:mod:`twin.validation.sampling`)."""

    RANDOM = "random"  # each sample from its own random stream (SeedSequence(seed, spawn_key=(i,)))
    SOBOL = "sobol"  # point i of one scrambled Sobol' sequence seeded from seed


def sampling(value, name: str = "sampling") -> Sampling:
    """The :class:`Sampling` called ``value``; :class:`ParameterError` naming ``name`` otherwise."""
    try:
        return Sampling(value)
    except ValueError:
        raise ParameterError(name, value, "one of " + ", ".join(s.value for s in Sampling)) from None


@dataclass(frozen=True)
class StatisticsSettings:
    """The Monte Carlo's statistics (:mod:`twin.validation.statistics`; module docstring: why these defaults)."""

    confidence: float = 0.95  # of every interval: the exceedance probability's and the quantiles'
    quantiles: tuple[float, ...] = (0.5, 0.95, 0.99)  # of each mismatch metric, with their intervals
    sensitivity_bins: int = 10  # bins of the first-order sensitivity index (fewer if a bin held < 5 samples)

    def __post_init__(self):
        require_finite("confidence", self.confidence)
        if not 0.0 < self.confidence < 1.0:
            raise ParameterError("confidence", self.confidence, "a probability in (0, 1), such as 0.95")
        if not isinstance(self.quantiles, (tuple, list)) or not self.quantiles:
            raise ParameterError("quantiles", self.quantiles, "a non-empty list of probabilities in (0, 1)")
        for i, q in enumerate(self.quantiles):
            if isinstance(q, bool) or not isinstance(q, (int, float)) or not math.isfinite(q) or not 0.0 < q < 1.0:
                raise ParameterError(f"quantiles[{i}]", q, "a probability in (0, 1)")
        object.__setattr__(self, "quantiles", tuple(sorted({float(q) for q in self.quantiles})))
        _require_count("sensitivity_bins", self.sensitivity_bins, 2)


#: The mismatch metrics a question can be about (keys of a Monte Carlo record's ``mismatch``).
QUESTION_METRICS = ("max_rad", "rms_rad")


@dataclass(frozen=True)
class QuestionSettings:
    """The question the Monte Carlo stops on once decided (:mod:`twin.validation.question`)."""

    stop_when_decided: bool = False  # run in batches, stop once every design's question is decided
    metric: str = "max_rad"  # the mismatch metric asked about: max_rad or rms_rad
    exceedance_limit: float = 0.01  # the question: is P(metric > mismatch_max_rad) below this?
    batch_samples: int = 128  # samples between two looks
    max_samples: int = 1024  # the last look: undecided there, the run stops undecided

    def __post_init__(self):
        if not isinstance(self.stop_when_decided, bool):
            raise ParameterError("stop_when_decided", self.stop_when_decided, "true or false")
        if self.metric not in QUESTION_METRICS:
            raise ParameterError("metric", self.metric, "one of " + ", ".join(QUESTION_METRICS))
        require_finite("exceedance_limit", self.exceedance_limit)
        if not 0.0 < self.exceedance_limit < 1.0:
            raise ParameterError("exceedance_limit", self.exceedance_limit, "a probability in (0, 1), such as 0.01")
        _require_count("batch_samples", self.batch_samples, 1)
        _require_count("max_samples", self.max_samples, 1)
        if self.max_samples > MAX_SAMPLES:
            raise ParameterError("max_samples", self.max_samples, f"a whole number in 1..{MAX_SAMPLES}")
        if self.batch_samples > self.max_samples:
            raise ParameterError("batch_samples", self.batch_samples,
                                 f"at most max_samples = {self.max_samples}")


@dataclass(frozen=True)
class MonteCarloSettings:
    """How the Monte Carlo samples are drawn and run (:mod:`twin.validation.sampling`)."""

    samples: int = 100  # number of perturbed plants (0: no Monte Carlo)
    seed: int = 0  # root of every sample's random stream
    backlash_pct: float = 20.0  # half-width of the uniform perturbation of alpha, % of nominal
    friction_pct: float = 20.0  # ... of each disc's LuGre levels F_c, F_s (one factor per disc)
    stiffness_pct: float = 10.0  # ... of each belt's stiffness K_L, K_drive_belt (one factor each)
    chunk_size: int = 16  # samples per executor task (the results do not depend on it)
    fault_samples: tuple[int, ...] = ()  # sample indices run with the injected fault
    fault_K_L_scale: float = 1e6  # the fault: K_L times this (the twin's integration diverges)
    physics_timestep: float = 2e-4  # s, the Monte Carlo's MuJoCo step (belt-twin convergence)
    physics_integrator: Integrator = Integrator.IMPLICITFAST  # MuJoCo's integrator of the Monte Carlo runs
    sampling: Sampling = Sampling.RANDOM  # how the samples' uniforms are drawn: random streams or Sobol' points
    backend: str = "mujoco-batch"  # the engine backend stepping the runs (twin.engine.backends: checked there)

    def __post_init__(self):
        _require_count("samples", self.samples, 0)
        if self.samples > MAX_SAMPLES:
            raise ParameterError("samples", self.samples, f"a whole number in 0..{MAX_SAMPLES} (the records "
                                                          "of every sample are held in memory)")
        _require_count("seed", self.seed, 0)
        for name in ("backlash_pct", "friction_pct", "stiffness_pct"):
            _require_percent(name, getattr(self, name))
        _require_count("chunk_size", self.chunk_size, 1)
        if self.chunk_size > MAX_SAMPLES:  # a task's records are held at once: bounded like the samples
            raise ParameterError("chunk_size", self.chunk_size, f"a whole number in 1..{MAX_SAMPLES}")
        if not isinstance(self.fault_samples, (tuple, list)):
            raise ParameterError("fault_samples", self.fault_samples, "a list of sample indices >= 0")
        for i, index in enumerate(self.fault_samples):
            _require_count(f"fault_samples[{i}]", index, 0)
        object.__setattr__(self, "fault_samples", tuple(sorted(set(self.fault_samples))))
        require_positive("fault_K_L_scale", self.fault_K_L_scale)
        require_positive("physics_timestep", self.physics_timestep)
        object.__setattr__(self, "physics_integrator", integrator(self.physics_integrator, "physics_integrator"))
        object.__setattr__(self, "sampling", sampling(self.sampling))
        if not isinstance(self.backend, str) or not self.backend:
            raise ParameterError("backend", self.backend, "the name of an engine backend, such as mujoco-batch")


@dataclass(frozen=True)
class ValidationSettings:
    """Everything ``belt-twin validate`` reads from the scenario.

    ``reduced_K_L_scale`` multiplies the reduced model's belt stiffness, and
    only the reduced model's: 1 is the consistent pair (the same ``K_L`` as
    the twin). Any other value gives the reduced model a deliberately wrong
    parameter, which the consistency check must catch (exit code 1): the way
    to check the check.
    """

    reduced_K_L_scale: float = 1.0
    # rad: RMS load-angle error of the reference-run step (implicitfast, 1e-4 s) against the fine reference,
    # every controller at the four vertices, exact angles (belt-twin convergence; docs/physics-step.md);
    # each budget entry says whether it is above it. Re-measure it when changing physics_timestep.
    integration_floor_rms_rad: float = 2.2e-5
    thresholds: Thresholds = field(default_factory=Thresholds)
    monte_carlo: MonteCarloSettings = field(default_factory=MonteCarloSettings)
    statistics: StatisticsSettings = field(default_factory=StatisticsSettings)
    question: QuestionSettings = field(default_factory=QuestionSettings)

    def __post_init__(self):
        require_positive("reduced_K_L_scale", self.reduced_K_L_scale)
        require_positive("integration_floor_rms_rad", self.integration_floor_rms_rad)
        for name, cls in (("thresholds", Thresholds), ("monte_carlo", MonteCarloSettings),
                          ("statistics", StatisticsSettings), ("question", QuestionSettings)):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(name, getattr(self, name), f"a {cls.__name__}")
