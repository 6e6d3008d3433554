"""The fit's progress, one line per optimizer iteration: the residual, the parameters that moved, the time.

The optimizer (:func:`mujoco.minimize.least_squares`, through ``sysid.optimize``) calls
:meth:`IterationProgress.callback` after every iteration with its trace; the line says which
horizon of the log is being fitted, the residual RMS in encoder counts after the iteration's
step (and before it), the fitted parameters that step moved most (in % of their value), the
time since the fit started and a bound on what is left: at most the iterations the horizon
has left, at the pace so far.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

#: How many of the parameters that moved most a line names.
MOVED_SHOWN = 3


def moved(names, before: np.ndarray, after: np.ndarray, *, shown: int = MOVED_SHOWN) -> str:
    """The parameters that moved most from ``before`` to ``after`` (physical values), as ``K +1.2 %``."""
    change = np.where(before != 0, 100.0 * (after - before) / np.where(before != 0, np.abs(before), 1.0), 0.0)
    order = [i for i in np.argsort(-np.abs(change), kind="stable") if change[i] != 0][:shown]
    return ", ".join(f"{names[i]} {change[i]:+.2g} %" for i in order) or "none"


class IterationProgress:
    """One line per iteration to ``emit`` (a :meth:`twin.process.progress.Progress.note`)."""

    def __init__(self, emit: Callable[[str], None], *, names, to_values: Callable[[np.ndarray], np.ndarray],
                 max_iterations: int, horizons: int):
        self.emit, self.names, self.to_values = emit, tuple(names), to_values
        self.max_iterations, self.horizons = max_iterations, horizons
        self.start = time.perf_counter()
        self.horizon, self.samples, self._previous, self._horizon_start = 0, 0, None, self.start

    @classmethod
    def of(cls, emit: Callable[[str], None] | None, pmap, *, max_iterations: int,
           horizons: int) -> "IterationProgress | None":
        """The lines of a fit of ``pmap``'s parameters (physical values ``A x + b``); ``None`` without ``emit``."""
        if emit is None:
            return None
        return cls(emit, names=pmap.names, to_values=lambda x: pmap.A @ x + pmap.b,
                   max_iterations=max_iterations, horizons=horizons)

    def begin_horizon(self, samples: int, x: np.ndarray) -> None:
        """A new leading part of the log (``samples`` samples) fitted from the coordinates ``x``."""
        self.horizon += 1
        self.samples = samples
        self._previous = self.to_values(np.asarray(x, dtype=float).ravel()[:len(self.names)])
        self._horizon_start = time.perf_counter()

    def callback(self, trace) -> None:
        """The optimizer's ``iter_callback``: one line for its latest iteration (or its end)."""
        log = trace[-1]
        now = time.perf_counter()
        size = None if log.residual is None else np.asarray(log.residual).size
        x = np.asarray(log.candidate, dtype=float).ravel()
        head = f"  fit {self.horizon}/{self.horizons} ({self.samples} samples)"
        if log.step is None:  # the optimizer's last entry: the end point, no step taken
            self.emit(f"{head}: stopped after {len(trace) - 1} iterations, residual RMS "
                      f"{_rms(log.objective, size):.4g} counts; {now - self.start:.1f} s elapsed")
            return
        i = len(trace)
        after = self.to_values((x + np.asarray(log.step, dtype=float).ravel())[:len(self.names)])
        left = max(self.max_iterations - i, 0)
        pace = (now - self._horizon_start) / i
        self.emit(f"{head}, iteration {i}: residual RMS {_rms(log.objective - log.reduction, size):.4g} counts "
                  f"(from {_rms(log.objective, size):.4g}); moved: {moved(self.names, self._previous, after)}; "
                  f"{now - self.start:.1f} s elapsed, at most {left} more iterations (~{left * pace:.0f} s)")
        self._previous = after


def _rms(objective: float, size: int | None) -> float:
    """The residual's RMS from the quadratic objective ``0.5 r.r`` of ``size`` residuals (encoder counts)."""
    if not size:
        return math.nan
    return math.sqrt(max(2.0 * float(objective), 0.0) / size)


def optimizer_hook(report: IterationProgress | None, samples: int, x: np.ndarray) -> dict:
    """The optimizer's keyword arguments for one part of the log: its ``iter_callback``, or none."""
    if report is None:
        return {}
    report.begin_horizon(samples, x)
    return {"iter_callback": report.callback}
