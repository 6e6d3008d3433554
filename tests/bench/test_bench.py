"""``belt-twin bench``: every figure measured and written, in its CI form (``--quick``).

No test here asserts a time: the bench's figures are checked for presence,
finiteness and the counts the quick sizes ask for, and the raw-stepping baseline
for stepping the very states of the closed loop (its final state bit for bit,
checked here, not read from the bench's report).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest

from controllers.registry import paper_names
from support.checkout import belt_twin_argv, checkout_env
from twin.bench import TARGET_SAMPLES, ClosedLoopBench, MonteCarloBench, ReproduceBench, SynthesisBench, \
    check_targets
from twin.cli import main
from twin.process.cores import cores
from twin.scenario import Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("bench")

CLOSED_LOOP = ("twin_s", "build_s", "raw_step_s", "raw_rest_s", "reduced_s", "twin_over_raw",
               "twin_over_raw_rest", "reduced_over_twin", "raw_step_us")
SYNTHESIS = ("first_s", "repeated_s", "synthesis_s", "margins_s")
MONTE_CARLO = ("one_by_one_s", "one_by_one_per_s", "batched_s", "batched_per_s", "sweep_serial_s",
               "sweep_serial_per_s", "sweep_all_cores_s", "sweep_all_cores_per_s", "projected_s", "stepping_s",
               "stepping_floor_s", "physics_step", "command_s", "command_projected_s")
REPRODUCE = ("reproduce_s", "session_s", "session_share")
RENDER = ("render_fps", "video_fps")
CALIBRATION = ("log_s", "samples", "parameters", "physics_steps", "fit_s", "iterations", "rollouts", "rollout_s",
               "fit_over_rollouts", "residual_counts")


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
    env = checkout_env(HOME=str(home), MUJOCO_GL="egl", XDG_CACHE_HOME=str(home / "cache"),
                       XDG_CONFIG_HOME=str(home / "config"), XDG_DATA_HOME=str(home / "data"))
    out = root / "bench.json"
    proc = subprocess.run(belt_twin_argv("bench", "--quick", "--quiet", "--json", str(out)),
                          cwd=root, env=env, capture_output=True, text=True, timeout=600)
    return proc, out, root


def test_quick_bench_exits_0_writes_the_json_and_prints_the_table(quick):
    proc, out, root = quick
    assert proc.returncode == 0, proc.stderr
    assert out.is_file()
    assert sorted(p.name for p in root.iterdir()) == ["bench.json", "home"]  # nothing else left behind
    for line in ("twin / raw stepping", "raw mj_step, the run's torques replayed", "reduced closed loop",
                 "Monte Carlo one by one", "Monte Carlo batched", "Monte Carlo sweep, one process",
                 "Monte Carlo sweep, all cores", f"belt-twin validate --samples {TARGET_SAMPLES}, projected",
                 "its C stepping alone at", "share of the one-process sweep outside C",
                 "of which Rerun logging", "rendering", "calibration: 1 parameter,",
                 "one rollout of the log", "Monte Carlo on the warp backend"):
        assert line in proc.stdout
    for name in paper_names():
        assert f"synthesis {name}: first / repeated" in proc.stdout
        row = next(line for line in proc.stdout.splitlines() if line.startswith(f"synthesis {name}: first"))
        assert row.rstrip().endswith("LMI <= 0.3 s: n/a (quick)")  # the target judges the LMI, not the total
    assert f"wrote {out}" in proc.stdout
    paper_case = Scenario().box.paper_case().name
    assert f"twin closed loop, 0.2 s {paper_case} (2000 steps)" in proc.stdout  # the case that ran, by name


def test_every_figure_is_a_finite_positive_number(quick):
    _, out, _ = quick
    data = json.loads(out.read_text())
    assert data["quick"] is True
    _positive(data["closed_loop"], CLOSED_LOOP, "closed_loop")
    assert sorted(data["synthesis"]) == sorted(paper_names())
    for name in paper_names():
        _positive(data["synthesis"][name], SYNTHESIS, f"synthesis.{name}")
    _positive(data["monte_carlo"], MONTE_CARLO, "monte_carlo")
    _positive(data["reproduce"], REPRODUCE, "reproduce")
    _positive(data["render"], RENDER, "render")
    _positive(data["calibration"], CALIBRATION, "calibration")
    _positive(data, ("total_s",), "report")
    assert data["machine"]["cores"] == cores()
    assert data["machine"]["mujoco"] and data["machine"]["python"]
    # when and at which commit: what the README's times say of themselves (twin.bench.readme)
    import datetime

    assert datetime.datetime.fromisoformat(data["machine"]["date_utc"]).utcoffset() == datetime.timedelta(0)
    assert data["machine"]["commit"] is None or re.fullmatch(r"[0-9a-f]{7,40}\+?", data["machine"]["commit"])
    # the short commands: model timed whole (exit 0), the others not run on the quick sizes, never a time
    commands = data["commands"]
    assert list(commands) == ["model", "excite", "convergence --quick"]
    assert commands["model"]["code"] == 0 and commands["model"]["seconds"] > 0
    assert all(commands[c]["code"] is None and commands[c]["seconds"] is None for c in ("excite",
                                                                                        "convergence --quick"))
    assert 0 < data["reproduce"]["review_check_s"]  # `review --check` of the folder reproduce wrote: it matched


def test_the_figures_count_what_the_quick_sizes_ask(quick):
    """Counts against the default scenario's numbers, written here: 0.2 s at 0.1 ms physics, 1 ms control.

    No ratio of the bench's own timings is recomputed here (that would repeat its
    formulas): the timings are only checked for being positive, and a part for
    being at most its whole.
    """
    _, out, _ = quick
    data = json.loads(out.read_text())
    cl, mc, rp, render = data["closed_loop"], data["monte_carlo"], data["reproduce"], data["render"]
    assert cl["seconds"] == pytest.approx(0.2, rel=1e-12)
    assert cl["physics_steps"] == 2000 and cl["control_samples"] == 200
    assert cl["case"] == Scenario().box.paper_case().name  # the case that ran, named (not None)
    assert cl["build_s"] < cl["twin_s"]  # building the twin is a part of the twin's run
    assert mc["samples"] == cores() == mc["workers"] and mc["controllers"] == len(paper_names())
    assert rp["runs"] == len(paper_names()) * 2 * 4  # every controller on both plants at the 4 vertices
    assert 0 < rp["session_s"] < rp["reproduce_s"] and rp["session_bytes"] > 0
    assert 2 <= render["frames"] <= 8 and [render["width"], render["height"]] == [160, 120]
    for name in paper_names():
        s = data["synthesis"][name]
        assert s["synthesis_s"] <= s["repeated_s"] and s["solver_iterations"] >= 1
    mc_settings = Scenario().validation.monte_carlo  # the Monte Carlo's own step, and the whole command
    assert (mc["physics_step"], mc["integrator"]) == (mc_settings.physics_timestep,
                                                      mc_settings.physics_integrator.value)
    assert 0.0 <= mc["outside_c_share"] <= 1.0
    assert mc["command_samples"] == mc["samples"]
    assert mc["command_s"] < mc["command_projected_s"]  # the measured command is a part of the projection
    warp = data["warp"]  # timed on a CUDA device only, of the quick sizes' samples
    assert warp["samples"] == mc["samples"] and (warp["status"] == "ran") == (warp["sweep_s"] is not None)
    assert 0 <= mc["fixed_s"] <= mc["command_s"] and mc["fixed_s"] < mc["command_floor_s"]
    cb = data["calibration"]  # a 0.5 s synthetic log, K_L alone
    assert cb["samples"] == 500 and cb["parameters"] == 1
    assert cb["physics_steps"] == (cb["samples"] - 1) * (cl["physics_steps"] // cl["control_samples"])
    assert 0 <= cb["truth_in_interval"] <= cb["parameters"]


def test_raw_stepping_replays_the_closed_loop_bit_for_bit():
    """The baseline (``twin.bench.closed_loop.replay_torques``) steps the very states of the closed loop.

    Checked here on a 0.1 s run, not read from the bench's own ``replay_exact``
    flag: the replayed final state equals the trajectory's last sample exactly, and
    a replay with one torque changed by 1e-9 N m does not.
    """
    import dataclasses

    from twin.bench.closed_loop import replay_torques
    from twin.plant.builder import build_twin
    from twin.engine.loop import LoopSettings
    from twin.engine.scalar import run_closed_loop
    from twin.design.designs import design_one
    from twin.plant.physics import twin_ids
    from twin.scenario import Scenario

    scenario = dataclasses.replace(Scenario(), duration=0.1)
    design = design_one(scenario, "hinf")
    case = scenario.box.paper_case()
    trajectory = run_closed_loop(scenario=scenario, design=design, plant_kind="twin", case=case)
    twin = build_twin(plant=scenario.plant, case=case, effects=scenario.effects,
                      physics_timestep=scenario.physics_timestep, scene=False)
    ids = twin_ids(twin.model)
    substeps = LoopSettings.from_scenario(scenario, scenario.effects).substeps
    torques = trajectory.tau[:-1].tolist()
    assert max(abs(t) for t in torques) > 0.01  # the controller acted
    data = replay_torques(twin.model, ids, torques, substeps)
    final = (data.qpos[ids.qpos_drive], data.qpos[ids.qpos_load], data.qvel[ids.qvel_load])
    assert final == (trajectory.theta_d[-1], trajectory.theta_l[-1], trajectory.omega_l[-1])
    assert data.qvel[ids.qvel_drive] == trajectory.omega_d[-1]
    torques[len(torques) // 2] += 1e-9
    other = replay_torques(twin.model, ids, torques, substeps)
    assert (other.qpos[ids.qpos_drive], other.qvel[ids.qvel_drive]) != (trajectory.theta_d[-1],
                                                                        trajectory.omega_d[-1])


def test_targets_are_listed_and_not_judged_on_quick_sizes(quick):
    _, out, _ = quick
    targets = json.loads(out.read_text())["targets"]
    assert sorted(targets) == sorted(["twin_over_raw", f"monte_carlo_{TARGET_SAMPLES}", "reproduce",
                                      *(f"synthesis_{n}" for n in paper_names()),
                                      *(f"refinement_{n}" for n in paper_names())])
    assert all(t["met"] is None for t in targets.values())
    assert targets["twin_over_raw"]["limit"] == 1.5 and targets["reproduce"]["limit"] == 60.0
    assert all(targets[f"synthesis_{n}"]["limit"] == 0.3 and targets[f"refinement_{n}"]["limit"] == 3.0
               for n in paper_names())
    synthesis = json.loads(out.read_text())["synthesis"]
    assert all(1.0 <= synthesis[n]["refined_tightness"] <= 1.10 for n in paper_names())


def _figures(*, ratio: float, synthesis: float, projected: float, reproduce: float,
             refinement: float = 3.0) -> dict:
    cl = ClosedLoopBench(controller="hinf", case="vertex1", seconds=5.0, physics_steps=50000,
                         control_samples=5000, repeats=1, twin_s=ratio, build_s=0.01, raw_step_s=1.0,
                         raw_rest_s=1.0, reduced_s=1.0, twin_over_raw=ratio, twin_over_raw_rest=ratio,
                         reduced_over_twin=1.0, raw_step_us=20.0, replay_exact=True)
    syn = tuple(SynthesisBench(controller=n, first_s=synthesis, repeated_s=synthesis, synthesis_s=synthesis,
                               certificate_s=0.0, solver_iterations=10, margins_s=synthesis,
                               refinement_s=refinement, refined_tightness=1.0) for n in paper_names())
    mc = MonteCarloBench(samples=2, controllers=3, seconds=5.0, workers=2, one_by_one_s=1.0,
                         one_by_one_per_s=2.0, batched_s=1.0, batched_per_s=2.0, sweep_serial_s=1.0,
                         sweep_serial_per_s=2.0, sweep_all_cores_s=1.0, sweep_all_cores_per_s=2.0,
                         projected_s=1.0, physics_step=5e-4, integrator="rk4", stepping_s=0.1,
                         stepping_floor_s=50.0, outside_c_share=0.5, command_samples=2, command_s=1.0,
                         command_projected_s=projected, fixed_s=0.5, command_floor_s=50.5)
    rp = ReproduceBench(seconds=5.0, runs=30, reproduce_s=reproduce, comparison_s=reproduce / 2, session_s=1.0,
                        session_share=1.0 / reproduce, session_bytes=1)
    return dict(synthesis=syn, closed_loop=cl, monte_carlo=mc, reproduce=rp)


def test_the_full_sweep_steps_the_commands_chunks():
    """At full size each worker steps one chunk of ``validate``'s own size (the projection's condition)."""
    from twin.bench.timing import BenchSizes

    scenario = Scenario()
    chunk = scenario.validation.monte_carlo.chunk_size
    for workers in (1, 2, 3):
        sizes = BenchSizes.full(scenario, workers=workers)
        assert (sizes.samples, sizes.workers) == (chunk * workers, workers)  # measure_throughput: chunk each


def test_a_target_is_met_at_its_limit_and_missed_just_above():
    at = {t.name: t.met for t in check_targets(quick=False, **_figures(ratio=1.5, synthesis=0.3, projected=60.0,
                                                                       reproduce=60.0))}
    assert all(at.values()) and len(at) == 3 + 2 * len(paper_names())
    above = check_targets(quick=False, **_figures(ratio=1.5 + 1e-9, synthesis=0.3 + 1e-9,
                                                  projected=60.0 + 1e-9, reproduce=60.0 + 1e-9,
                                                  refinement=3.0 + 1e-9))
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
