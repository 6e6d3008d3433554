"""Every design's gain scored on every design's objective: is each design best on its own?

A design's *objective* is the true worst case, over its own points (its
synthesis vertices and the dense grid of the inertia box) and on the loop its
spec's ``objective_loop`` names (the sampled loop that runs by default), of
what it minimizes: the H-infinity norm of its performance channel ``T_zw``
(``hinf``, ``hinf_backlash``) or its LQ cost ``trace(Sigma0 P)``
(``robust_lq``), each with its own weights. Another design's gain is scored
on that objective by mapping it onto the objective's states by name: a state
the gain does not feed back gets a zero gain (``robust_lq``'s law on
``hinf``'s six-state model feeds back no bristle estimate, as it runs); a gain
on a state the objective's model lacks (a bristle feedback on the four-state
model) cannot be scored and is reported as ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from controllers.augmentation import ServoModel
from controllers.refined import worst_case


def embed_gain(K: Sequence[float], names_from: Sequence[str], names_to: Sequence[str]) -> np.ndarray | None:
    """``K`` (on ``names_from``) as a gain on ``names_to``; ``None`` if it feeds back a state ``names_to`` lacks."""
    gains = dict(zip(names_from, (float(k) for k in K)))
    if any(g != 0.0 for n, g in gains.items() if n not in names_to):
        return None
    return np.array([[gains.get(n, 0.0) for n in names_to]])


@dataclass(frozen=True)
class CrossObjectives:
    """``values[objective][gain]``: the true worst case of ``gain``'s design on ``objective``'s design."""

    values: dict[str, dict[str, float | None]]

    def best(self, objective: str) -> str:
        """The gain that scores lowest on ``objective``."""
        row = {g: v for g, v in self.values[objective].items() if v is not None}
        return min(row, key=row.get)

    def own_gap(self, objective: str) -> float:
        """``own / best - 1`` on ``objective``: 0 when the design is best on its own objective."""
        row = self.values[objective]
        return row[objective] / row[self.best(objective)] - 1.0

    def to_dict(self) -> dict:
        return {"values": self.values,
                "best": {o: self.best(o) for o in self.values},
                "own_is_best": {o: self.best(o) == o for o in self.values},
                "own_gap": {o: self.own_gap(o) for o in self.values}}


def cross_objectives(designs: Mapping, points: Mapping[str, Sequence[ServoModel]], *,
                     gains: Mapping | None = None) -> CrossObjectives:
    """Score every gain of ``gains`` (default ``designs``) on every design's objective.

    ``designs`` maps a name to a :class:`~controllers.design.Design` with an
    objective; ``points[name]`` are the dense-grid models of that design (its
    vertices are its own ``design.vertices``); ``gains`` may add designs
    without an objective of their own (a tuned baseline), scored on the others'.
    """
    values = {}
    for o, target in designs.items():
        pts = [*target.vertices, *points[o]]
        cov = getattr(target.spec, "initial_covariance", None) if target.bound_name == "cost_bound" else None
        row = {}
        for g, source in (designs if gains is None else gains).items():
            K = embed_gain(source.K, source.state_names, target.state_names)
            row[g] = None if K is None else worst_case(pts, target.output, K, cov, loop=target.spec.objective_loop,
                                                       sample_time=target.sample_time)
        values[o] = row
    return CrossObjectives(values=values)
