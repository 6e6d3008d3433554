"""The closed-loop API: many runs of the twin in one call, on a backend chosen by name.

:func:`run_batch` runs every :class:`~twin.engine.batch.SimSpec` of a call in
closed loop on the twin and returns one :class:`~twin.engine.batch.BatchRun`
per simulation, in their order, whichever backend steps them:

``mujoco-batch`` (the default)
    :func:`twin.engine.batch.run_twin_batch`: ``mujoco.batch`` in C on the CPU,
    the controllers in numpy.
``scalar``
    :func:`twin.engine.scalar.run_closed_loop`, one run after the other.
``warp`` (registered where MuJoCo Warp is installed: ``pip install -e ".[gpu]"``)
    :func:`twin.engine.warp_backend.run_warp_batch`: every run a world of
    MuJoCo Warp, on a GPU where there is one; its parity with ``mujoco-batch``
    is the Monte Carlo's accuracy rule, not the bit (single precision).

The two CPU backends agree bit for bit on every completed run (``tests/engine/test_engine_backends.py``).
A run that diverges carries the same :class:`~twin.engine.batch.Failure` (time and
cause) in both; the batched backend keeps the rows before it, the scalar one
holds ``nan`` in every row (the scalar loop raises, its rows are not returned).

Another backend (one on a GPU, say) is a module with a function of the
:class:`Backend` signature and one :func:`register_backend` line at the foot of
this module; the studies call :func:`run_batch` and never import a backend.
"""

from __future__ import annotations

import importlib.util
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


#: What the ``warp`` backend needs where it is not installed.
WARP_INSTALL = 'MuJoCo Warp: pip install -e ".[gpu]" provides it'
#: Backends known but not installed here: name -> what provides them.
_MISSING: dict[str, str] = {}


def check_backend(backend: object, parameter: str = "backend") -> str:
    """``backend`` if it is a registered backend; else :class:`ParameterError` naming ``parameter``, the value,
    the backends there are and, for a known one that is not installed, what installs it."""
    if isinstance(backend, str) and backend in _BACKENDS:
        return backend
    if isinstance(backend, str) and backend in _MISSING:
        raise ParameterError(parameter, backend, f"an installed backend ({', '.join(_BACKENDS)}): "
                                                 f"{backend} needs {_MISSING[backend]}")
    missing = "".join(f"; {name} needs {what}" for name, what in _MISSING.items())
    raise ParameterError(parameter, backend, "one of " + ", ".join(_BACKENDS) + missing)


def backend_device(backend: str) -> str:
    """Where ``backend`` steps, in words (``CPU``; the Warp backend's device: ``cuda:0 (NVIDIA H100 ...)``)."""
    if check_backend(backend) == "warp":
        from twin.engine.warp_backend import device_name

        return device_name()
    return "CPU"


def run_batch(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None = None,
              backend: str = DEFAULT_BACKEND, nthread: int = 1) -> list[BatchRun]:
    """Every simulation of ``sims`` in closed loop on the twin, by ``backend``.

    ``scenario``, ``sims``, ``effects`` and ``nthread`` are those of
    :func:`twin.engine.batch.run_twin_batch`.
    """
    return _BACKENDS[check_backend(backend)](scenario=scenario, sims=sims, effects=effects, nthread=nthread)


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


def _warp(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None,
          nthread: int) -> list[BatchRun]:
    from twin.engine.warp_backend import run_warp_batch  # Warp and MuJoCo Warp: 3 s to import, when used

    return run_warp_batch(scenario=scenario, sims=sims, effects=effects, nthread=nthread)


register_backend(DEFAULT_BACKEND, _mujoco_batch)
register_backend("scalar", _scalar)
if importlib.util.find_spec("mujoco_warp") is not None:
    register_backend("warp", _warp)
else:
    _MISSING["warp"] = WARP_INSTALL
