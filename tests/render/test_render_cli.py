"""``belt-twin render``: default output, progress, bad input (exit 2, nothing written), GL backends.

The backend failures run ``python -m twin render`` in a child process (the
backend is fixed when the process imports ``mujoco``); the rest calls
``twin.cli.main`` in-process with ``MUJOCO_GL=egl`` and a temporary HOME.
"""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys

import av
import numpy as np
import pytest

from support.checkout import belt_twin_argv, checkout_env
from twin.cli import main
from twin.render.gl_backend import library_missing
from twin.runs.folder import atomic_run_folder
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario


def short_run() -> Trajectory:
    """0.5 s of a twin run: the load turning a quarter turn, the drive geared to it."""
    t = np.arange(0.0, 0.5005, 1e-3)
    theta_l = math.pi / 2 * t / 0.5
    zeros = np.zeros_like(t)
    return Trajectory(t=t, ref=np.full_like(t, math.pi / 2), theta_d=4 * theta_l, theta_l=theta_l,
                      omega_d=zeros, omega_l=zeros, tau=0.2 * np.cos(6 * t), backlash_angle=zeros,
                      friction_d=zeros, friction_l=zeros)


@pytest.fixture
def run_dir(tmp_path, tmp_home, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    out = tmp_path / "run"
    with atomic_run_folder(out) as run:
        run.write_scenario(Scenario())
        run.write_trajectory(short_run(), controller="hinf", plant_kind="twin", case="vertex1")
        run.write_trajectory(short_run(), controller="hinf", plant_kind="reduced", case="vertex1")
        run.write_trajectory(short_run(), controller="robust_lq", plant_kind="twin", case="vertex2")
    return out


def contents(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


class FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


# --------------------------------------------------------------------------- working runs


def test_render_writes_the_default_video_with_progress_on_a_tty(run_dir, monkeypatch, capsys):
    err = FakeTTY()
    monkeypatch.setattr(sys, "stderr", err)
    assert main(["render", str(run_dir), "--size", "160x120", "--fps", "12"]) == 0
    out = run_dir / "video" / "hinf__twin__vertex1.mp4"
    printed = capsys.readouterr().out
    assert printed.startswith(f"wrote {out}: 7 frames, 160x120, 12 fps") and "MUJOCO_GL=egl" in printed
    assert err.getvalue().endswith("render hinf__twin__vertex1.mp4: 7/7 frames (100 %)\n")
    with av.open(str(out)) as container:
        stream = container.streams.video[0]
        assert stream.frames == 7 and stream.average_rate == 12
        assert (stream.codec_context.width, stream.codec_context.height) == (160, 120)


def test_a_folder_with_one_twin_run_renders_that_run(tmp_path, tmp_home, monkeypatch, capsys):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    out = tmp_path / "one"
    with atomic_run_folder(out) as run:  # what `belt-twin simulate --controller robust_lq --case vertex3` writes
        run.write_scenario(Scenario())
        run.write_trajectory(short_run(), controller="robust_lq", plant_kind="twin", case="vertex3")
    assert main(["render", str(out), "--size", "96x64", "--fps", "4", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert (out / "video" / "robust_lq__twin__vertex3.mp4").is_file()
    assert f"belt-twin review {out} shows it" in printed


def test_the_run_to_render_is_the_only_match_else_hinf_at_the_papers_case():
    from twin.commands.render import choose_run
    from twin.runs.folder import RunKey

    runs = [RunKey("hinf", "twin", "vertex1"), RunKey("hinf", "twin", "vertex2"),
            RunKey("robust_lq", "twin", "vertex2")]
    assert choose_run(runs, controller=None, case=None, paper_case="vertex1") == runs[0]
    assert choose_run(runs, controller="robust_lq", case=None, paper_case="vertex1") == runs[2]
    assert choose_run(runs, controller=None, case="vertex2", paper_case="vertex1") == RunKey("hinf", "twin", "vertex2")
    assert choose_run(runs[2:], controller=None, case=None, paper_case="vertex1") == runs[2]
    assert choose_run([], controller=None, case=None, paper_case="vertex1") == runs[0]  # then: not found


def test_render_options_and_quiet(run_dir, tmp_path, monkeypatch, capsys):
    err = FakeTTY()
    monkeypatch.setattr(sys, "stderr", err)
    target = tmp_path / "lq.mp4"
    assert main(["render", str(run_dir), "--controller", "robust_lq", "--case", "vertex2",
                 "--camera", "top", "--no-overlay", "--size", "96x64", "--fps", "10",
                 "--out", str(target), "--quiet"]) == 0
    assert err.getvalue() == ""  # --quiet: no progress line
    assert "camera top" in capsys.readouterr().out
    assert not (run_dir / "video").exists()  # --out elsewhere: the run folder is untouched
    with av.open(str(target)) as container:
        assert container.streams.video[0].frames == 6


def test_render_without_a_tty_prints_no_progress(run_dir, capsys):
    assert main(["render", str(run_dir), "--size", "96x64", "--fps", "4"]) == 0
    assert capsys.readouterr().err == ""


def test_unset_mujoco_gl_probes_egl_first(run_dir, monkeypatch, capsys):
    monkeypatch.delenv("MUJOCO_GL")
    assert main(["render", str(run_dir), "--size", "96x64", "--fps", "4"]) == 0
    assert "MUJOCO_GL=egl" in capsys.readouterr().out
    assert "MUJOCO_GL" not in os.environ  # the choice is not written into the environment


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("args, message", [
    (["--size", "161x120"], "--size = '161x120': expected even width and height"),
    (["--size", "640"], "--size = '640': expected WIDTHxHEIGHT"),
    (["--fps", "0"], "--fps = 0.0: expected a frame rate in 1..240"),
    (["--fps", "fast"], "--fps = 'fast': expected a frame rate"),
    (["--controller", "lq"], "--controller/--case = 'lq/vertex1': expected a twin run of the folder: "
                             "one of hinf/vertex1, robust_lq/vertex2"),
    (["--case", "vertex9"], "'hinf/vertex9'"),
    (["--controller", "a__b"], "--controller = 'a__b'"),
    (["--camera", "side"], "--camera = 'side': expected one of the scene's cameras: overview, top"),
    (["--out", "video.avi"], "--out = 'video.avi': expected a file name ending in .mp4"),
])
def test_bad_input_exits_2_and_writes_nothing(run_dir, args, message, capsys):
    before = contents(run_dir)
    size = [] if "--size" in args else ["--size", "96x64"]
    assert main(["render", str(run_dir), *size, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("belt-twin render: error: ") and message in err
    assert contents(run_dir) == before


def test_a_missing_or_reduced_only_folder_is_refused(tmp_path, tmp_home, monkeypatch, capsys):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    assert main(["render", str(tmp_path / "nowhere")]) == 2
    assert "RUN_DIR" in capsys.readouterr().err
    out = tmp_path / "reduced"
    with atomic_run_folder(out) as run:
        run.write_scenario(Scenario())
        run.write_trajectory(short_run(), controller="hinf", plant_kind="reduced", case="vertex1")
    assert main(["render", str(out)]) == 2
    assert "only reduced-model runs (hinf/vertex1); a video needs a twin run" in capsys.readouterr().err


# --------------------------------------------------------------------------- GL backends


def belt_twin(run_dir, env_changes, *args):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(env_changes)
    return subprocess.run(belt_twin_argv("render", str(run_dir), *args), env=checkout_env(env),
                          capture_output=True, text=True, timeout=300)


def test_a_backend_that_does_not_exist_exits_2_saying_what_to_install(run_dir):
    before = contents(run_dir)
    done = belt_twin(run_dir, {"MUJOCO_GL": "bogus"})
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert "MUJOCO_GL = 'bogus': expected one of egl, osmesa, glfw" in done.stderr
    assert "apt-get install libegl1 libgl1-mesa-dri" in done.stderr
    assert "apt-get install libosmesa6" in done.stderr
    assert contents(run_dir) == before


def test_a_backend_that_cannot_make_a_context_exits_2_and_writes_nothing(run_dir):
    """GLFW without a display: the context fails after the command has started."""
    before = contents(run_dir)
    done = belt_twin(run_dir, {"MUJOCO_GL": "glfw"}, "--size", "96x64")
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert "belt-twin render: error: MUJOCO_GL = 'glfw': expected a backend that can create an " \
           "OpenGL context" in done.stderr
    assert "headless, use MUJOCO_GL=egl" in done.stderr
    assert contents(run_dir) == before


def _osmesa_on_this_machine() -> bool:
    """Whether libOSMesa is installed, asked of the dynamic linker's cache (``ldconfig -p``),
    independently of :func:`twin.render.gl_backend.library_missing`."""
    listing = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=True).stdout
    return "libOSMesa.so" in listing


def test_the_library_probe_agrees_with_the_linker_and_with_a_double_at_the_os_boundary(monkeypatch):
    """``library_missing`` against ``ldconfig -p`` here, and both answers through a ctypes double."""
    import ctypes
    import ctypes.util

    assert (library_missing("osmesa") is None) == _osmesa_on_this_machine()

    def refuse(name, *args, **kwargs):
        raise OSError(f"{name}: cannot open shared object file")

    monkeypatch.setattr(ctypes, "CDLL", refuse)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    assert library_missing("osmesa") == "libOSMesa not found"
    assert library_missing("egl") == "libEGL not found"
    monkeypatch.setattr(ctypes, "CDLL", lambda name, *a, **k: object())
    assert library_missing("osmesa") is None and library_missing("egl") is None


def test_osmesa_without_its_library_exits_2_naming_the_package(run_dir):
    """The branch is the machine's, known independently (ldconfig), so neither can pass by mistake."""
    done = belt_twin(run_dir, {"MUJOCO_GL": "osmesa"}, "--size", "96x64", "--fps", "4")
    if not _osmesa_on_this_machine():
        assert done.returncode == 2 and "Traceback" not in done.stderr
        assert "libOSMesa not found" in done.stderr and "apt-get install libosmesa6" in done.stderr
        assert not (run_dir / "video").exists()
    else:  # OSMesa installed here: it renders
        assert done.returncode == 0, done.stderr
        assert (run_dir / "video" / "hinf__twin__vertex1.mp4").is_file()


# --------------------------------------------------------------------------- where the video goes


def test_out_in_a_read_only_folder_is_one_line_exit_2_before_any_frame(run_dir, tmp_path, monkeypatch, capsys):
    from support.folders import read_only_folder

    why = read_only_folder(tmp_path / "ro", monkeypatch)
    monkeypatch.setattr("twin.render.gl_backend.ensure_backend", lambda: pytest.fail("reached the GL backend"))
    before = contents(run_dir)
    assert main(["render", str(run_dir), "--out", str(tmp_path / "ro" / "x.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"belt-twin render: error: --out = '{tmp_path / 'ro' / 'x.mp4'}': expected a writable folder "
                   f"({why})")
    assert list((tmp_path / "ro").iterdir()) == [] and contents(run_dir) == before


def test_a_users_file_is_not_overwritten_without_force_and_a_rendered_video_is(run_dir, tmp_path, capsys):
    from twin.render.settings import VIDEO_COMMENT, rendered_by_belt_twin

    mine = tmp_path / "mine.mp4"
    mine.write_bytes(b"my holiday video")
    args = ["render", str(run_dir), "--size", "96x64", "--fps", "4", "--out", str(mine)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"--out = '{mine}'" in err and "--force replaces it" in err, err
    assert mine.read_bytes() == b"my holiday video" and not list(tmp_path.glob(".mine.mp4*"))  # no temporary
    assert main(args + ["--force"]) == 0
    with av.open(str(mine)) as container:
        assert container.metadata["comment"] == VIDEO_COMMENT
        assert container.streams.video[0].frames == 3  # 0.5 s at 4 fps, both ends
    assert rendered_by_belt_twin(mine)
    assert main(args) == 0  # belt-twin's own video: replaced without --force
    # the default path in the run folder: a file of the user's there is refused the same way
    default = run_dir / "video" / "hinf__twin__vertex1.mp4"
    default.parent.mkdir()
    default.write_bytes(b"not a render")
    assert main(["render", str(run_dir), "--size", "96x64", "--fps", "4"]) == 2
    assert "RUN_DIR = " in capsys.readouterr().err and default.read_bytes() == b"not a render"
