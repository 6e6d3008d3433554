"""Faults users met, one test per fault: each reproduces what a user did and checks the answer.

1 divergence, 2 bounded computation, 3 run folders keep the user's files, 4 ``review --check``
compares values, 5 SIGTERM and stale partials, 6 ``review``'s viewer ends with it, 7 checkpoints
and worker pools, 8 small inconsistencies, 9 a library call from a plain script.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from test_review_folder import make_run_folder
from twin.cli import main
from twin.errors import ParameterError
from twin.runs.folder import RUN_MARKER, atomic_run_folder

ROOT = Path(__file__).resolve().parents[1]


def _env(**extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), **extra)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return env


def _dead_pid() -> int:
    """The process id of a process that has ended (and been reaped)."""
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    return int(done.stdout)


def _gone(pid: int, timeout: float) -> bool:
    """Whether process ``pid`` ends (or is a zombie) within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except (FileNotFoundError, ProcessLookupError):
            return True
        time.sleep(0.05)
    return False


def _children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    parents[int(entry)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
    out, frontier = [], [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out += kids
        frontier += kids
    return out


# ------------------------------------------------------------------ 1 divergence


def test_1_a_diverging_run_is_one_line_exit_3_naming_the_first_warning_and_its_joint(isolated, capsys,
                                                                                      monkeypatch):
    _, cwd = isolated
    # The builder refuses a step that cannot resolve the drive-belt mode (twin.scenario.integration):
    # with that check bypassed the stiff belt reaches MuJoCo, whose divergence is what is reported here.
    monkeypatch.setattr("twin.plant.builder.check_step", lambda **kw: None)
    (cwd / "s.toml").write_text("[plant]\nK_drive_belt = 1e9\n")  # h sqrt(K/J_idler) >> 2
    code = main(["simulate", "--scenario", "s.toml", "--controller", "robust_lq", "--plant", "twin",
                 "--case", "vertex1", "--out", "D"])
    err = capsys.readouterr().err
    assert code == 3 and len(err.splitlines()) == 1, err
    assert "mjWARN_BADQACC at the joint 'drive'" in err and "(step" not in err
    t = float(err.split("diverged at t = ")[1].split(" s")[0])
    # MuJoCo's first warning, not the 50-sample check point (0.05 s) that found it; a whole
    # physics step (1e-4 s, to the 4 printed digits)
    assert 0 < t < 0.05 and abs(t / 1e-4 - round(t / 1e-4)) < 1e-6
    assert sorted(p.name for p in cwd.iterdir()) == ["s.toml"]  # nothing written
    # the run up to the last control instant before that time does not diverge
    (cwd / "short.toml").write_text(f"duration = {math.floor(t / 1e-3) * 1e-3}\n[plant]\nK_drive_belt = 1e9\n")
    assert main(["simulate", "--scenario", "short.toml", "--controller", "robust_lq", "--plant", "twin",
                 "--case", "vertex1", "--out", "ok"]) == 0


# ------------------------------------------------------------------ 2 bounded computation


class _Loop:
    """A two-state loop ``x' = diag(-1, -fast) x`` driven into state 2 (duck-types ServoModel)."""

    def __init__(self, fast: float):
        self.A = np.diag([-1.0, -fast])
        self.B1 = np.array([[0.0, 0.0], [0.0, 1.0]])
        self.B2 = np.zeros((2, 1))


def test_2_the_step_response_refuses_more_samples_than_its_limit_and_simulates_below():
    from controllers.certificate import MAX_STEP_SAMPLES, step_response

    K = np.zeros((1, 2))
    # horizon 8 s (slowest pole 1 1/s), dt = 0.1 / fastest pole
    fast = 1.5 * MAX_STEP_SAMPLES * 0.1 / 8.0
    refused = step_response(_Loop(fast), K, reference=1.0, time_step=0.1 / fast)
    assert refused.horizon == 0.0 and math.isinf(refused.peak_torque)
    ok = step_response(_Loop(100.0), K, reference=1.0, time_step=1e-3)
    assert ok.horizon == pytest.approx(8.0) and ok.peak_torque == 0.0


@pytest.mark.parametrize("make, name, limit", [
    (lambda: __import__("controllers.spec", fromlist=["x"]).DesignSpec(grid_points=300), "grid_points", "1..30"),
    (lambda: __import__("twin.scenario", fromlist=["x"]).Scenario(duration=1e7), "duration", "1000000"),
    (lambda: __import__("twin.scenario.validation_settings", fromlist=["x"]).MonteCarloSettings(samples=10**12),
     "samples", "100000"),
])
def test_2_inputs_that_cannot_be_computed_in_bounded_memory_are_refused_naming_the_limit(make, name, limit):
    with pytest.raises(ValueError) as info:
        make()
    assert info.value.name == name and limit in info.value.expected


# ------------------------------------------------------------------ 3 the user's files


def _write_run(run) -> None:
    run.write_text("report.md", "# run\n")
    run.write_text("trajectories/a__twin__vertex1.csv", "t\n")


def test_3_replacing_a_run_folder_keeps_files_the_run_did_not_write(tmp_path):
    out = tmp_path / "paper"
    with atomic_run_folder(out) as run:
        _write_run(run)
        run.write_text("figures/old.png", "x")
    (out / "notes.txt").write_text("mine")
    (out / "video").mkdir()
    (out / "video" / "hinf__twin__vertex1.mp4").write_bytes(b"rendered later")
    with atomic_run_folder(out) as run:
        _write_run(run)
        run.write_text("report.md", "# second\n")
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "video" / "hinf__twin__vertex1.mp4").read_bytes() == b"rendered later"
    assert (out / "report.md").read_text() == "# second\n"
    assert not (out / "figures").exists()  # the earlier run's own entry, not rewritten: gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper"]
    # a folder of an earlier version (empty marker): its contract entries are the run's
    (out / RUN_MARKER).write_text("")
    with atomic_run_folder(out) as run:
        run.write_text("metrics.json", "{}")
    assert (out / "notes.txt").is_file() and (out / "video").is_dir() and not (out / "report.md").exists()


# ------------------------------------------------------------------ 4 review --check


@pytest.fixture
def reviewed(tmp_path, isolated):
    run = make_run_folder(tmp_path / "runs", cases=("vertex1",), controllers=("hinf",))
    assert main(["review", str(run), "--check"]) == 0
    return run


def test_4_review_check_compares_values_and_metrics_in_one_line(reviewed, capsys):
    capsys.readouterr()
    path = reviewed / "trajectories" / "hinf__twin__vertex1.csv"
    original = path.read_text()
    rows = list(csv.reader(original.splitlines()))
    col = rows[0].index("theta_l")
    for r in rows[1:]:
        r[col] = repr(float(r[col]) + 1.0)
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    assert main(["review", str(reviewed), "--check"]) == 1
    out = capsys.readouterr().out
    assert len(out.splitlines()) == 1 and "theta_l" in out and "values differ" in out
    path.write_text(original)
    (reviewed / "metrics.json").unlink()
    assert main(["review", str(reviewed), "--check"]) == 1
    out = capsys.readouterr().out
    assert len(out.splitlines()) == 1 and "metrics.json: missing" in out


def test_4_a_changed_metric_is_found(reviewed, capsys):
    doc = json.loads((reviewed / "metrics.json").read_text())
    doc["hinf"]["twin"]["vertex1"]["iae"] *= 1.001
    (reviewed / "metrics.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["review", str(reviewed), "--check"]) == 1
    assert "hinf__twin__vertex1: iae" in capsys.readouterr().out


# ------------------------------------------------------------------ 5 SIGTERM, stale partials


def test_5_sigterm_is_answered_like_ctrl_c_and_leaves_nothing(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "twin", "simulate", "--controller", "robust_lq",
                             "--plant", "twin", "--case", "vertex1", "--out", str(out)],
                            cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".run.*.partial")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        assert proc.poll() is None, "the run ended before it could be terminated"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and err.strip() == "belt-twin simulate: interrupted (SIGTERM)"
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_5_a_later_run_removes_the_stale_partials_of_its_own_target_only(tmp_path):
    from twin.scenario.tomlio import temp_path_beside

    dead, alive = _dead_pid(), os.getpid()
    stale = [tmp_path / f".paper.{dead}-abcd1234.partial", tmp_path / ".paper.abcd1234.partial"]
    kept = [tmp_path / f".paper.{alive}-live0000.partial",  # a run still going
            tmp_path / f".other.{dead}-abcd1234.partial",  # another target
            tmp_path / f".paper.{dead}-nomarker.partial"]  # not written by belt-twin
    for p in stale + kept:
        p.mkdir()
        if p.name != f".paper.{dead}-nomarker.partial":
            (p / RUN_MARKER).write_text("")
    with atomic_run_folder(tmp_path / "paper") as run:
        run.write_text("report.md", "x")
    assert not any(p.exists() for p in stale) and all(p.exists() for p in kept)
    video = tmp_path / "v.mp4"
    old_tmp = tmp_path / f".v.mp4.{dead}-abcd1234.tmp"
    old_tmp.write_bytes(b"half a video")
    temp_path_beside(video).unlink()
    assert not old_tmp.exists()


# ------------------------------------------------------------------ 6 review's viewer


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _kill_serving(port: int) -> None:
    """Kill what this test started: processes whose command line holds its own random port."""
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as fh:
                args = fh.read().split(b"\0")
        except OSError:
            continue
        if entry.isdigit() and b"--web-viewer-port" in args and str(port).encode() in args:
            try:
                os.kill(int(entry), signal.SIGKILL)
            except OSError:
                pass


def test_6_the_viewer_ends_with_review_even_when_review_is_killed(reviewed, tmp_path):
    web, grpc = _free_port(), _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "twin", "review", str(reviewed), "--web-port", str(web),
                             "--grpc-port", str(grpc)], env=_env(HOME=str(tmp_path / "home")),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids: list[int] = []
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving"), line + proc.stderr.read()
        kids = _children(proc.pid)
        assert kids  # the rerun launcher and its viewer, the watchdog
        proc.kill()  # SIGKILL: no handler of ours runs
        proc.wait(timeout=10)
        assert all(_gone(k, 15) for k in kids)
    finally:
        if proc.poll() is None:
            proc.kill()
        _kill_serving(web)


def test_6_a_busy_port_is_refused_before_serving_and_rerun_is_found_beside_python(reviewed, capsys,
                                                                                 monkeypatch):
    from twin.commands.review import find_viewer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        capsys.readouterr()
        assert main(["review", str(reviewed), "--web-port", str(port), "--grpc-port", str(_free_port())]) == 2
        out, err = capsys.readouterr()
        assert "serving" not in out and f"--web-port = {port}" in err
    monkeypatch.setenv("PATH", "")
    assert find_viewer() == str(Path(sys.executable).parent / "rerun")


# ------------------------------------------------------------------ 7 checkpoints, pools


def test_7_a_checkpoint_record_of_the_wrong_shape_is_dropped_not_fatal(tmp_path):
    from twin.engine.checkpoint import Checkpoint
    from twin.validation.tasks import result_problem

    cp = Checkpoint(tmp_path / ".x.resume", "f" * 64)
    cp.start({})
    pair = {"controller": "hinf", "case": "vertex2", "status": "compared", "max_mismatch_rad": 1e-4,
            "rms_mismatch_rad": 5e-5, "twin_failure": None, "reduced_failure": None}
    cp.append("consistency/hinf/vertex1", "garbage")
    cp.append("consistency/hinf/vertex2", pair)
    cp.append("mc/3", {"index": 4, "controllers": {}})
    stored = cp.load(check=lambda k, v: result_problem(k, v, controllers=["hinf"]))
    assert stored == {"consistency/hinf/vertex2": pair}
    assert [k for k, _ in cp.dropped] == ["consistency/hinf/vertex1", "mc/3"]


def test_7_a_refused_scheduler_leaves_no_resume_file(tmp_path, isolated, monkeypatch, capsys):
    import twin.process.executors as executors

    import twin.commands.validate as command

    monkeypatch.setattr(executors, "DASK_CONNECT_TIMEOUT", "1s")

    def designed(*args, **kwargs):
        raise AssertionError("the designs were made before the scheduler was reached")

    monkeypatch.setattr(command, "designs_from_args", designed)  # the scheduler is checked before any work
    (tmp_path / "s.toml").write_text("duration = 0.05\n[validation.monte_carlo]\nsamples = 1\n")
    assert main(["validate", "--scenario", str(tmp_path / "s.toml"), "--executor", "dask", "--scheduler",
                 "tcp://127.0.0.1:1", "--out", str(tmp_path / "v"), "--quiet"]) == 2
    assert "--scheduler" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd", "home", "s.toml"]


_POOL_SCRIPT = textwrap.dedent("""
    import os, time
    from twin.process.executors import open_executor

    with open_executor("local", workers=1) as pool:
        print(pool.submit(os.getpid).result(), flush=True)
        time.sleep(120)
""")


@pytest.mark.parametrize("how", ["script", "stdin"])
def test_7_9_a_plain_script_runs_the_pool_and_its_workers_end_when_it_is_killed(tmp_path, how):
    """No ``__main__`` guard, run as a file and as ``python -``: the worker answers; SIGKILL the
    script and the worker ends too."""
    script = tmp_path / "plain.py"
    script.write_text(_POOL_SCRIPT)
    args = [sys.executable, str(script)] if how == "script" else [sys.executable, "-"]
    proc = subprocess.Popen(args, cwd=tmp_path, env=_env(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    worker = None
    try:
        if how == "stdin":
            proc.stdin.write(_POOL_SCRIPT)
        proc.stdin.close()
        line = proc.stdout.readline()
        assert line.strip().isdigit(), line + proc.stderr.read()
        worker = int(line)
        assert worker != proc.pid
        proc.kill()
        proc.wait(timeout=10)
        assert _gone(worker, 15)
    finally:
        if worker is not None:
            try:
                os.kill(worker, signal.SIGKILL)
            except OSError:
                pass
        if proc.poll() is None:
            proc.kill()


# ------------------------------------------------------------------ 8 small inconsistencies


def test_8_out_empty_plant_flag_and_design_into_a_folder_of_user_files(isolated, capsys, monkeypatch):
    import twin.commands.simulate as simulate
    import twin.commands.validate as validate

    def designed(*args, **kwargs):
        raise AssertionError("the designs were made before --out was checked")

    _, cwd = isolated
    for command in (simulate, validate):  # a bad --out is refused before the designs' work
        monkeypatch.setattr(command, "designs_from_args", designed)
    assert main(["simulate", "--controller", "hinf", "--plant", "reduced", "--case", "vertex1", "--out", ""]) == 2
    assert "--out = ''" in capsys.readouterr().err and list(cwd.iterdir()) == []
    mine = cwd / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    for argv in (["simulate", "--controller", "hinf", "--plant", "reduced", "--case", "vertex1"],
                 ["validate", "--samples", "1", "--quiet"]):
        assert main([*argv, "--out", str(mine)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--out = " in err and "holds other files" in err, err
    assert main(["simulate", "--controller", "hinf", "--plant", "bogus", "--case", "vertex1"]) == 2
    assert "error: --plant = 'bogus'" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "nofile.toml", "--controller", "hinf", "--plant", "twin",
                 "--case", "vertex1"]) == 2
    assert "error: --scenario = 'nofile.toml'" in capsys.readouterr().err
    assert main(["design", "--out", str(mine)]) == 2
    assert "error: --out = " in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]


def test_8_an_empty_mujoco_gl_is_unset_not_glfw():
    from twin.render.gl_backend import ProbeResult, ensure_backend

    tried = []

    def probe(name):
        tried.append(name)
        return ProbeResult(name, True, "stub")

    assert ensure_backend(environ={"MUJOCO_GL": ""}, probe=probe).name == "egl" and tried == ["egl"]


def test_8_library_warnings_do_not_come_before_the_one_error_line(tmp_path):
    run = make_run_folder(tmp_path, cases=("vertex1",), controllers=("hinf",))
    done = subprocess.run([sys.executable, "-m", "twin", "render", str(run), "--quiet"], cwd=tmp_path,
                          env=_env(MUJOCO_GL="glfw", HOME=str(tmp_path)), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1, done.stderr
    assert done.stderr.startswith("belt-twin render: error: MUJOCO_GL = 'glfw'")
