"""``belt-twin bench``: every figure measured and written, in its CI form (``--quick``).

No test here asserts a time: the bench's figures are checked for presence,
finiteness and their arithmetic relations, and the raw-stepping baseline for
stepping the very states of the closed loop (its final state bit for bit).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from controllers.design import DESIGNS
from twin.bench import TARGET_SAMPLES, ClosedLoopBench, MonteCarloBench, ReproduceBench, SynthesisBench, \
    check_targets
from twin.cli import main

CLOSED_LOOP = ("twin_s", "build_s", "raw_step_s", "raw_rest_s", "reduced_s", "twin_over_raw",
               "twin_over_raw_rest", "reduced_over_twin", "raw_step_us")
SYNTHESIS = ("first_s", "repeated_s", "synthesis_s")
MONTE_CARLO = ("one_by_one_s", "one_by_one_per_s", "batched_s", "batched_per_s", "sweep_serial_s",
               "sweep_serial_per_s", "sweep_all_cores_s", "sweep_all_cores_per_s", "projected_s", "stepping_s",
               "stepping_floor_s")
REPRODUCE = ("reproduce_s", "session_s", "session_share")
RENDER = ("render_fps", "video_fps")


def _positive(section: dict, keys, where: str) -> None:
    for key in keys:
        value = section[key]
        assert isinstance(value, (int, float)) and not isinstance(value, bool), f"{where}.{key} = {value!r}"
        assert math.isfinite(value) and value > 0, f"{where}.{key} = {value!r}"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """One ``belt-twin bench --quick --json FILE`` in a fresh process, as CI runs it."""
    root = tmp_path_factory.mktemp("bench")
    home = root / "home"
    home.mkdir()
    env = dict(os.environ, HOME=str(home), MUJOCO_GL="egl", XDG_CACHE_HOME=str(home / "cache"),
               XDG_CONFIG_HOME=str(home / "config"), XDG_DATA_HOME=str(home / "data"))
    out = root / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "twin", "bench", "--quick", "--quiet", "--json", str(out)],
                          cwd=root, env=env, capture_output=True, text=True, timeout=600)
    return proc, out, root


def test_quick_bench_exits_0_writes_the_json_and_prints_the_table(quick):
    proc, out, root = quick
    assert proc.returncode == 0, proc.stderr
    assert out.is_file()
    assert sorted(p.name for p in root.iterdir()) == ["bench.json", "home"]  # nothing else left behind
    for line in ("twin / raw stepping", "raw mj_step, the run's torques replayed", "reduced closed loop",
                 "Monte Carlo one by one", "Monte Carlo batched", "Monte Carlo sweep, one process",
                 "Monte Carlo sweep, all cores",
                 "of which Rerun logging", "rendering"):
        assert line in proc.stdout
    for name in DESIGNS:
        assert f"synthesis {name}: first / repeated" in proc.stdout
    assert f"wrote {out}" in proc.stdout


def test_every_figure_is_a_finite_positive_number(quick):
    _, out, _ = quick
    data = json.loads(out.read_text())
    assert data["quick"] is True
    _positive(data["closed_loop"], CLOSED_LOOP, "closed_loop")
    assert sorted(data["synthesis"]) == sorted(DESIGNS)
    for name in DESIGNS:
        _positive(data["synthesis"][name], SYNTHESIS, f"synthesis.{name}")
    _positive(data["monte_carlo"], MONTE_CARLO, "monte_carlo")
    _positive(data["reproduce"], REPRODUCE, "reproduce")
    _positive(data["render"], RENDER, "render")
    _positive(data, ("total_s",), "report")
    assert data["machine"]["cores"] == os.cpu_count()
    assert data["machine"]["mujoco"] and data["machine"]["python"]


def test_the_figures_agree_with_each_other(quick):
    """Ratios from the same run's timings; sizes as measured."""
    _, out, _ = quick
    data = json.loads(out.read_text())
    cl, mc, rp, sizes = data["closed_loop"], data["monte_carlo"], data["reproduce"], data["sizes"]
    assert cl["twin_over_raw"] == pytest.approx(cl["twin_s"] / cl["raw_step_s"], rel=1e-12)
    assert cl["twin_over_raw_rest"] == pytest.approx(cl["twin_s"] / cl["raw_rest_s"], rel=1e-12)
    assert cl["reduced_over_twin"] == pytest.approx(cl["reduced_s"] / cl["twin_s"], rel=1e-12)
    assert cl["raw_step_us"] == pytest.approx(cl["raw_step_s"] / cl["physics_steps"] * 1e6, rel=1e-12)
    assert cl["physics_steps"] == cl["control_samples"] * 10  # 1 ms control period, 0.1 ms physics step
    assert cl["seconds"] == pytest.approx(sizes["duration"], rel=1e-12)
    assert cl["build_s"] < cl["twin_s"] + cl["raw_step_s"]  # a part of the run, timed apart (no speed claim)
    for name in DESIGNS:
        s = data["synthesis"][name]
        assert s["certificate_s"] == pytest.approx(s["repeated_s"] - s["synthesis_s"], rel=1e-9, abs=1e-12)
        assert s["solver_iterations"] >= 1
    for way in ("one_by_one", "batched", "sweep_serial", "sweep_all_cores"):
        assert mc[f"{way}_per_s"] == pytest.approx(mc["samples"] / mc[f"{way}_s"], rel=1e-12)
    assert mc["samples"] == sizes["samples"] and mc["controllers"] == len(DESIGNS)
    assert mc["projected_s"] == pytest.approx(TARGET_SAMPLES / mc["sweep_all_cores_per_s"], rel=1e-12)
    assert mc["stepping_floor_s"] == pytest.approx(
        TARGET_SAMPLES * len(DESIGNS) * mc["stepping_s"] / os.cpu_count(), rel=1e-12)
    assert mc["workers"] == os.cpu_count()
    assert rp["runs"] == 30 and rp["session_bytes"] > 0
    assert 0 < rp["session_share"] < 1
    assert rp["session_share"] == pytest.approx(rp["session_s"] / rp["reproduce_s"], rel=1e-12)
    assert 2 <= data["render"]["frames"] <= sizes["render_frames"]  # the video's frames (render's own count)
    assert [data["render"]["width"], data["render"]["height"]] == sizes["render_size"]


def test_raw_stepping_replays_the_closed_loop_bit_for_bit(quick):
    """The baseline steps the states the closed loop stepped: the same final state, exactly."""
    _, out, _ = quick
    assert json.loads(out.read_text())["closed_loop"]["replay_exact"] is True


def test_targets_are_listed_and_not_judged_on_quick_sizes(quick):
    _, out, _ = quick
    targets = json.loads(out.read_text())["targets"]
    assert sorted(targets) == sorted(["twin_over_raw", f"monte_carlo_{TARGET_SAMPLES}", "reproduce",
                                      *(f"synthesis_{n}" for n in DESIGNS)])
    assert all(t["met"] is None for t in targets.values())
    assert targets["twin_over_raw"]["limit"] == 1.5 and targets["reproduce"]["limit"] == 60.0


def _figures(*, ratio: float, synthesis: float, projected: float, reproduce: float) -> dict:
    cl = ClosedLoopBench(controller="hinf", case="nominal", seconds=5.0, physics_steps=50000,
                         control_samples=5000, repeats=1, twin_s=ratio, build_s=0.01, raw_step_s=1.0,
                         raw_rest_s=1.0, reduced_s=1.0, twin_over_raw=ratio, twin_over_raw_rest=ratio,
                         reduced_over_twin=1.0, raw_step_us=20.0, replay_exact=True)
    syn = tuple(SynthesisBench(controller=n, first_s=synthesis, repeated_s=synthesis, synthesis_s=synthesis,
                               certificate_s=0.0, solver_iterations=10) for n in DESIGNS)
    mc = MonteCarloBench(samples=2, controllers=3, seconds=5.0, workers=2, one_by_one_s=1.0,
                         one_by_one_per_s=2.0, batched_s=1.0, batched_per_s=2.0, sweep_serial_s=1.0,
                         sweep_serial_per_s=2.0, sweep_all_cores_s=1.0, sweep_all_cores_per_s=2.0,
                         projected_s=projected, stepping_s=0.1, stepping_floor_s=50.0)
    rp = ReproduceBench(seconds=5.0, runs=30, reproduce_s=reproduce, comparison_s=reproduce / 2, session_s=1.0,
                        session_share=1.0 / reproduce, session_bytes=1)
    return dict(synthesis=syn, closed_loop=cl, monte_carlo=mc, reproduce=rp)


def test_a_target_is_met_at_its_limit_and_missed_just_above():
    at = {t.name: t.met for t in check_targets(quick=False, **_figures(ratio=1.5, synthesis=0.3, projected=60.0,
                                                                       reproduce=60.0))}
    assert all(at.values()) and len(at) == 3 + len(DESIGNS)
    above = check_targets(quick=False, **_figures(ratio=1.5 + 1e-9, synthesis=0.3 + 1e-9,
                                                  projected=60.0 + 1e-9, reproduce=60.0 + 1e-9))
    assert not any(t.met for t in above)


@pytest.mark.parametrize("args, message", [
    (["--json", "{missing}/bench.json"], "--json"),
    (["--json", "{dir}"], "a file, not a folder"),
    (["--workers", "0"], "--workers"),
])
def test_bad_arguments_exit_2_before_measuring(args, message, tmp_path, capsys):
    args = [a.format(missing=tmp_path / "no" / "such", dir=tmp_path) for a in args]
    assert main(["bench", "--quick", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("belt-twin bench: error:")
    assert list(tmp_path.iterdir()) == []
