"""Twin minus reduced model of each controller and case run on both plants."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from twin.review.inputs import SIGNALS, ReviewInputs
from twin.runs.folder import RunKey
from twin.runs.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class Mismatch:
    """Twin minus reduced model of one controller and case, on the twin's time grid."""

    controller: str
    case: str
    t: np.ndarray
    values: Mapping[str, np.ndarray]  # per trajectory column

    def peak(self, column: str) -> float:
        """``max |twin - reduced|`` of ``column``."""
        return float(np.max(np.abs(self.values[column])))

    def rms(self, column: str) -> float:
        """Root mean square of ``twin - reduced`` of ``column`` over the samples."""
        return float(np.sqrt(np.mean(self.values[column] ** 2)))


def mismatch(twin: Trajectory, reduced: Trajectory, *, controller: str,
             case: str) -> Mismatch | None:
    """Twin minus reduced for every signal; ``None`` if the two records do not overlap.

    Same sample instants (to 1e-9 s): plain differences. Otherwise the reduced
    model is interpolated linearly at the twin's instants inside the overlap.
    """
    t, tr = twin.t, reduced.t
    if t.shape == tr.shape and np.allclose(t, tr, rtol=0.0, atol=1e-9):
        return Mismatch(controller, case, t, {
            s.column: getattr(twin, s.column) - getattr(reduced, s.column) for s in SIGNALS})
    inside = (t >= tr[0]) & (t <= tr[-1])
    if not np.any(inside):
        return None
    ti = t[inside]
    return Mismatch(controller, case, ti, {
        s.column: getattr(twin, s.column)[inside] - np.interp(ti, tr, getattr(reduced, s.column))
        for s in SIGNALS})


def mismatches(folder: ReviewInputs) -> tuple[Mismatch, ...]:
    """Every controller and case of ``folder`` run on both plants, in display order."""
    out = []
    for case in folder.cases:
        for controller in folder.controller_names:
            twin = folder.trajectories.get(RunKey(controller, "twin", case))
            reduced = folder.trajectories.get(RunKey(controller, "reduced", case))
            if twin is not None and reduced is not None:
                m = mismatch(twin, reduced, controller=controller, case=case)
                if m is not None:
                    out.append(m)
    return tuple(out)
