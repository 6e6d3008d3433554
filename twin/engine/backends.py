"""The closed-loop API: many runs of the twin in one call, on a backend chosen by name.

:func:`run_batch` runs every :class:`~twin.engine.batch.SimSpec` of a call in
closed loop on the twin and returns one :class:`~twin.engine.batch.BatchRun`
per simulation, in their order, whichever backend steps them:

``mujoco-batch`` (the default)
    :func:`twin.engine.batch.run_twin_batch`: ``mujoco.batch`` in C on the CPU,
    the controllers in numpy.
``scalar``
    :func:`twin.engine.scalar.run_closed_loop`, one run after the other.

They agree bit for bit on every completed run (``tests/engine/test_engine_backends.py``).
A run that diverges carries the same :class:`~twin.engine.batch.Failure` (time and
cause) in both; the batched backend keeps the rows before it, the scalar one
holds ``nan`` in every row (the scalar loop raises, its rows are not returned).

Another backend (one on a GPU, say) is a module with a function of the
:class:`Backend` signature and one :func:`register_backend` line at the foot of
this module; the studies call :func:`run_batch` and never import a backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Protocol

import numpy as np

from twin.engine.batch import BatchRun, Failure, SimSpec, effects_per_sim, run_twin_batch
from twin.engine.loop import LoopSettings
from twin.engine.scalar import run_closed_loop
from twin.errors import ParameterError, RunDiverged
from twin.runs.trajectory import Trajectory
from twin.scenario import Effects, Scenario

DEFAULT_BACKEND = "mujoco-batch"


class Backend(Protocol):
    """Run ``sims`` on the twin under ``effects`` (one, or one per sim); one record per sim, in order.

    ``nthread`` is a hint (threads the backend may use); no result depends on it.
    """

    def __call__(self, *, scenario: Scenario, sims: Sequence[SimSpec],
                 effects: Effects | Sequence[Effects] | None, nthread: int) -> list[BatchRun]: ...


_BACKENDS: dict[str, Backend] = {}


def register_backend(name: str, backend: Backend) -> None:
    """Make ``backend`` available to :func:`run_batch` as ``name`` (a name is registered once)."""
    if not isinstance(name, str) or not name or name in _BACKENDS:
        raise ParameterError("backend", name, "a new, non-empty backend name")
    _BACKENDS[name] = backend


def backend_names() -> tuple[str, ...]:
    """The registered backends, in the order they were registered."""
    return tuple(_BACKENDS)


def run_batch(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None = None,
              backend: str = DEFAULT_BACKEND, nthread: int = 1) -> list[BatchRun]:
    """Every simulation of ``sims`` in closed loop on the twin, by ``backend``.

    ``scenario``, ``sims``, ``effects`` and ``nthread`` are those of
    :func:`twin.engine.batch.run_twin_batch`.
    """
    if backend not in _BACKENDS:
        raise ParameterError("backend", backend, "one of " + ", ".join(_BACKENDS))
    return _BACKENDS[backend](scenario=scenario, sims=sims, effects=effects, nthread=nthread)


def completed_run(trajectory: Trajectory, label: str) -> BatchRun:
    """A completed :class:`~twin.engine.batch.BatchRun` holding a scalar run's columns."""
    return BatchRun(label=label, t=trajectory.t, theta_d=trajectory.theta_d, theta_l=trajectory.theta_l,
                    omega_d=trajectory.omega_d, omega_l=trajectory.omega_l, tau=trajectory.tau, failure=None)


def _scalar(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None,
            nthread: int) -> list[BatchRun]:
    sims = list(sims)
    per_sim = effects_per_sim(scenario, sims, effects)
    out = []
    for sim, e in zip(sims, per_sim):
        try:
            out.append(completed_run(run_closed_loop(scenario=replace(scenario, plant=sim.plant), design=sim.design,
                                                     plant_kind="twin", case=sim.case, effects=e, label=sim.label),
                                     sim.label))
        except RunDiverged as err:
            loop = LoopSettings.from_scenario(scenario, e)
            t = np.arange(loop.samples + 1) * loop.sample_time  # the batched backend's instants
            nan = np.full(t.shape, np.nan)
            out.append(BatchRun(label=sim.label, t=t, theta_d=nan, theta_l=nan, omega_d=nan, omega_l=nan, tau=nan,
                                failure=Failure(err.time, err.cause)))
    return out


def _mujoco_batch(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None,
                  nthread: int) -> list[BatchRun]:
    return run_twin_batch(scenario=scenario, sims=sims, effects=effects, nthread=nthread)


register_backend(DEFAULT_BACKEND, _mujoco_batch)
register_backend("scalar", _scalar)
