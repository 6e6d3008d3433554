"""The bench's sizes (the issue's, or ``--quick``) and how it takes a time.

Timing: :func:`time.perf_counter`, the best of ``repeats`` runs (the least
disturbed by other processes on the machine) with the garbage collector paused.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from twin.errors import ParameterError
from twin.scenario import Scenario
from twin.process.cores import worker_count

#: Monte Carlo sweep size of the throughput target (samples of the scenario's duration).
TARGET_SAMPLES = 1000


@dataclass(frozen=True)
class BenchSizes:
    """How much each measurement runs. :meth:`full` is the targets' condition, :meth:`quick` CI's."""

    duration: float  # s simulated per closed-loop run and per Monte Carlo sample
    repeats: int  # best of this many (closed loop)
    synthesis_repeats: int  # calls per controller after the first
    samples: int  # Monte Carlo samples (each run by every controller)
    workers: int  # worker processes (all local cores)
    reproduce_duration: float  # s simulated per reproduce run
    render_frames: int
    render_size: tuple[int, int]
    calibration_log: float = 6.0  # s of excitation the calibration is timed on
    calibration_parameters: tuple[str, ...] = ("K_L", "c_belt", "backlash", "c_d", "c_l", "lugre_drive.coulomb",
                                               "lugre_drive.static", "lugre_load.coulomb", "lugre_load.static")

    def __post_init__(self):
        for name in ("duration", "reproduce_duration", "calibration_log"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
                    or not math.isfinite(value):
                raise ParameterError(name, value, "a duration > 0 s")
        for name, low in (("repeats", 1), ("synthesis_repeats", 1), ("samples", 1), ("workers", 1),
                          ("render_frames", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ParameterError(name, value, f"a whole number >= {low}")

    @classmethod
    def full(cls, scenario: Scenario, *, workers: int | None = None) -> "BenchSizes":
        """The scenario's duration (5 s: the targets' runs), best of 5, one Monte Carlo chunk per core.

        A chunk is ``validation.monte_carlo.chunk_size`` samples, stepped in one
        ``mujoco.batch`` as ``belt-twin validate`` steps them: a smaller chunk
        shares the controllers' Python among fewer runs, and a sweep of smaller
        chunks would project a slower command than the one that runs.
        """
        n = worker_count(workers, name="workers")
        samples = scenario.validation.monte_carlo.chunk_size * n
        return cls(duration=scenario.duration, repeats=5, synthesis_repeats=3, samples=samples, workers=n,
                   reproduce_duration=scenario.duration, render_frames=60, render_size=(640, 480))

    @classmethod
    def quick(cls, scenario: Scenario, *, workers: int | None = None) -> "BenchSizes":
        """Every measurement on small sizes (CI): 0.2 s runs, a few samples, a short reproduce
        (0.3 s: the effort matching needs the step's torque peak, within its first 0.15 s)."""
        n = worker_count(workers, name="workers")
        return cls(duration=min(0.2, scenario.duration), repeats=2, synthesis_repeats=1,
                   samples=n, workers=n,
                   reproduce_duration=min(0.3, scenario.duration), render_frames=8,
                   render_size=(160, 120), calibration_log=0.5, calibration_parameters=("K_L",))


def best_time(fn: Callable[[], object], *, repeats: int) -> float:
    """Best wall time of ``repeats`` calls of ``fn`` (s), the garbage collector paused."""
    return min(timed(fn)[0] for _ in range(repeats))


def timed(fn: Callable[[], object]) -> tuple[float, object]:
    """``(seconds, result)`` of one call of ``fn``, the garbage collector paused."""
    gc.collect()
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.perf_counter()
        result = fn()
        seconds = time.perf_counter() - start
    finally:
        if enabled:
            gc.enable()
    return seconds, result


def shorter_scenario(scenario: Scenario, duration: float) -> Scenario:
    return scenario if duration == scenario.duration else dataclasses.replace(scenario, duration=duration)
