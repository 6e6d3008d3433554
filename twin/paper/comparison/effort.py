"""The effort of one run: peak torque, torque energy, saturation.

The runtime law's torque is held over each control sample (zero-order hold):
the row ``k`` of a trajectory holds the torque applied from ``t_k`` to
``t_{k+1}``, and the last row's torque is recorded but never applied
(:func:`twin.engine.scalar.run_closed_loop`). The exact integral of
``tau^2`` over the run, ``[t_0, t_n]``, is therefore the left-rectangle sum

    E = sum_{k=0}^{n-1} tau_k^2 (t_{k+1} - t_k)      (N^2 m^2 s)

(a trapezoid sum would average neighbouring samples of a piecewise-constant
signal and differ by ``(tau_n^2 - tau_0^2) dt / 2``).

A run is **saturated** when the commanded torque reaches the limit: at least
one sample with ``|tau| >= torque_limit (1 - SATURATION_RTOL)``. The torque
column is the torque after saturation, so a saturated sample reads the limit
itself; the relative slack only absorbs the clip's rounding. The peak of a
saturated run is the limit, whatever the law asked for: it measures no effort.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.runs.trajectory import Trajectory

SATURATION_RTOL = 1e-9  # relative: |tau| this close to the limit counts as at the limit


def torque_energy(t, tau) -> float:
    """``integral tau^2 dt`` of the zero-order-held torque over ``[t_0, t_n]`` (module docstring), N^2 m^2 s."""
    t, tau = np.asarray(t, dtype=float), np.asarray(tau, dtype=float)
    return float(np.sum(tau[:-1] ** 2 * np.diff(t)))


def saturated_samples(tau, torque_limit: float) -> int:
    """How many samples of ``tau`` are at the limit (module docstring)."""
    return int(np.count_nonzero(np.abs(np.asarray(tau, dtype=float)) >= torque_limit * (1 - SATURATION_RTOL)))


@dataclass(frozen=True)
class Effort:
    """What one run's torque spent: its peak, its energy and its samples at the limit."""

    peak_torque_nm: float
    torque_energy: float  # N^2 m^2 s
    saturated_samples: int

    @property
    def saturated(self) -> bool:
        """At least one sample at the torque limit: the peak measures no effort."""
        return self.saturated_samples > 0

    def to_dict(self) -> dict:
        return {"peak_torque_nm": self.peak_torque_nm, "torque_energy_n2m2s": self.torque_energy,
                "saturated": self.saturated, "saturated_samples": self.saturated_samples}


def run_effort(traj: Trajectory, torque_limit: float) -> Effort:
    """The :class:`Effort` of a trajectory under ``torque_limit`` (N m)."""
    tau = np.asarray(traj.tau, dtype=float)
    return Effort(peak_torque_nm=float(np.abs(tau).max()), torque_energy=torque_energy(traj.t, tau),
                  saturated_samples=saturated_samples(tau, torque_limit))
