"""``belt-twin bench``'s Warp row: timed only on a CUDA device, never a CPU figure in its place."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import twin.engine.backends as backends
from twin.bench.report import warp_rows
from twin.bench.run import check_targets
from twin.bench.timing import TARGET_SAMPLES
from twin.bench.warp import WarpBench, bench_warp, why_not_run
from twin.scenario import Scenario

DESIGNS = {"a": None, "b": None, "c": None}  # never run: the bench says why before it designs or steps


def test_without_mujoco_warp_the_row_says_what_to_install(monkeypatch):
    monkeypatch.setattr(backends, "_BACKENDS", {k: v for k, v in backends._BACKENDS.items() if k != "warp"})
    w = bench_warp(Scenario(duration=0.2), DESIGNS, samples=4)
    assert not w.ran and w.status == 'not run: MuJoCo Warp is not installed (pip install -e ".[gpu]")'
    assert (w.twin_s, w.sweep_s, w.warm_up_s, w.us_per_world_step, w.device) == (None,) * 5
    ((label, figure, note),) = warp_rows(w, {})
    assert label == "Monte Carlo on the warp backend (4 samples x 3 runs of 0.2 s)" and figure == w.status


def test_without_a_cuda_device_it_is_not_run_and_no_target_is_judged():
    pytest.importorskip("mujoco_warp", reason='MuJoCo Warp is not installed (pip install -e ".[gpu]")')
    from twin.engine.warp_backend import has_cuda

    if has_cuda():
        pytest.skip("a CUDA device is present: the bench times the backend here")
    w = bench_warp(Scenario(duration=0.2), DESIGNS, samples=4)
    assert w.status == why_not_run() == "not run: no CUDA device" and w.twin_s is None
    assert warp_rows(w, {})[0][1] == "not run: no CUDA device"


def _ran(sweep_s: float) -> WarpBench:
    return WarpBench(status="ran", device="cuda:0 (a GPU)", samples=TARGET_SAMPLES, controllers=3, seconds=5.0,
                     physics_step=2e-4, warm_up_s=1.0, twin_s=sweep_s / 2, sweep_s=sweep_s, us_per_world_step=0.1)


def test_the_gpu_target_is_judged_only_where_the_backend_ran():
    """``sweep_s`` of the 1000 samples against 10 s: met at the limit, missed above; no target when not run."""
    others = dict(synthesis=(), closed_loop=SimpleNamespace(twin_over_raw=1.0),
                  monte_carlo=SimpleNamespace(command_projected_s=1.0), reproduce=SimpleNamespace(reproduce_s=1.0))
    name = f"monte_carlo_warp_{TARGET_SAMPLES}"

    def target(warp):
        return {t.name: t for t in check_targets(quick=False, warp=warp, **others)}.get(name)

    assert target(_ran(10.0)).met is True and target(_ran(10.0 + 1e-9)).met is False
    assert target(_ran(10.0)).limit == 10.0 and target(_ran(10.0)).unit == "s"
    assert target(None) is None
    not_run = bench_warp(Scenario(duration=0.2), DESIGNS, samples=4) if why_not_run() else None
    assert not_run is None or target(not_run) is None
    rows = warp_rows(_ran(8.0), {name: "<= 10 s: met"})
    assert rows[0][2] == "twin runs only, cuda:0 (a GPU)" and rows[1] == ("  the sweep on it, one chunk", "8.00 s",
                                                                        "<= 10 s: met")
