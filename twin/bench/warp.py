"""The Warp backend's bench: the Monte Carlo's runs as MuJoCo Warp worlds, timed on a CUDA device only.

The backend is for GPUs (on Warp's CPU device a world-step costs milliseconds),
so :func:`bench_warp` times it only where a CUDA device is present and
otherwise says why it did not (no CUDA device; MuJoCo Warp not installed):
never a CPU number in a GPU row. Where it runs it times, after one short
warm-up call (the kernels loaded, compiled on a machine's first run):

``twin_s``
    one :func:`twin.engine.backends.run_batch` on the ``warp`` backend of every
    run (``samples`` perturbed plants x every design, the Monte Carlo's step
    and integrator): the twin alone, one world per run;
``sweep_s``
    the validation's own sweep of those samples on it, as one chunk
    (:func:`twin.validation.montecarlo.run_chunk`: the twin's worlds, the
    reduced model's predictions on the CPU, the metrics and mismatches).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from twin.engine.backends import backend_names, run_batch
from twin.scenario import Scenario

WARP = "warp"


@dataclass(frozen=True)
class WarpBench:
    """The ``warp`` backend's times; ``status`` is ``ran`` or ``not run: <why>`` (then every time is ``None``)."""

    status: str
    device: str | None
    samples: int
    controllers: int
    seconds: float  # simulated per run
    physics_step: float  # s, the Monte Carlo's
    warm_up_s: float | None  # the first call (0.05 s runs): kernels loaded (compiled on a first run), models sent
    twin_s: float | None  # run_batch of every run on the warp backend
    sweep_s: float | None  # run_chunk of every sample on the warp backend, predictions and mismatches included
    us_per_world_step: float | None  # twin_s per physics step of one run, all runs added

    @property
    def ran(self) -> bool:
        return self.status == "ran"


def why_not_run() -> str | None:
    """Why the bench cannot time the Warp backend here (``None``: it can)."""
    if WARP not in backend_names():
        return 'not run: MuJoCo Warp is not installed (pip install -e ".[gpu]")'
    from twin.engine.warp_backend import has_cuda

    return None if has_cuda() else "not run: no CUDA device"


def bench_warp(scenario: Scenario, designs, *, samples: int) -> WarpBench:
    """``samples`` perturbed plants of ``scenario.duration``, every design, on the ``warp`` backend (module docstring)."""
    from twin.validation.montecarlo import ChunkTask, chunk_sims, run_chunk

    mc = replace(scenario.validation.monte_carlo, backend=WARP, fault_samples=(), samples=samples)
    sc = replace(scenario, validation=replace(scenario.validation, monte_carlo=mc))
    at_step = sc.monte_carlo_scenario()
    steps = round(scenario.duration / at_step.physics_timestep)
    base = dict(samples=samples, controllers=len(designs), seconds=scenario.duration,
                physics_step=at_step.physics_timestep)
    reason = why_not_run()
    if reason is not None:
        return WarpBench(status=reason, device=None, warm_up_s=None, twin_s=None, sweep_s=None,
                         us_per_world_step=None, **base)
    from twin.engine.warp_backend import device_name

    _, sims = chunk_sims(at_step, designs, range(samples))
    t0 = time.perf_counter()
    run_batch(scenario=replace(at_step, duration=0.05), sims=sims, backend=WARP)
    warm_up = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_batch(scenario=at_step, sims=sims, backend=WARP)
    twin_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_chunk(ChunkTask(scenario=sc, designs=dict(designs), indices=tuple(range(samples))))
    sweep_s = time.perf_counter() - t0
    return WarpBench(status="ran", device=device_name(), warm_up_s=warm_up, twin_s=twin_s, sweep_s=sweep_s,
                     us_per_world_step=1e6 * twin_s / (len(sims) * steps), **base)
