"""``belt-twin review``: --check, the exit codes, and the viewer decision (never started here)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from test_review_folder import make_run_folder
from twin.cli import main
from twin.commands.review import ViewerMode, has_display, plan_viewer
from twin.errors import ParameterError


@pytest.fixture
def run(tmp_path, isolated):
    return make_run_folder(tmp_path / "runs", cases=("vertex1",))


def test_check_writes_the_missing_recording_and_lists_it(run, capsys):
    assert not (run / "session.rrd").exists()
    assert main(["review", str(run), "--check", "--verbose"]) == 0
    out = capsys.readouterr().out
    assert (run / "session.rrd").is_file() and (run / "session.rbl").is_file()
    assert f"wrote {run / 'session.rrd'}" in out
    assert "application belt_twin" in out
    assert "time range: 0 .. 0.12 s" in out
    assert "/twin/hinf/vertex1/load_angle  samples=121  0 .. 0.12 s" in out
    assert "/mismatch/robust_lq/vertex1/load_angle  samples=121" in out
    assert "ok: 32 series match their CSV columns" in out  # 4 runs x 8 columns, value by value
    home, cwd = run.parents[1] / "home", run.parents[1] / "cwd"
    assert list(home.iterdir()) == [] and list(cwd.iterdir()) == []


def test_check_reads_an_existing_recording_without_rewriting_it(run, capsys):
    main(["review", str(run), "--check"])
    before = (run / "session.rrd").stat().st_mtime_ns
    capsys.readouterr()
    assert main(["review", str(run), "--check"]) == 0
    assert "wrote" not in capsys.readouterr().out
    assert (run / "session.rrd").stat().st_mtime_ns == before
    assert main(["review", str(run), "--check", "--rebuild"]) == 0
    assert "wrote" in capsys.readouterr().out


def test_check_fails_when_the_recording_no_longer_matches_the_folder(run, capsys):
    main(["review", str(run), "--check"])
    csv = run / "trajectories" / "hinf__twin__vertex1.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:-20]) + "\n")  # 20 samples fewer than recorded
    capsys.readouterr()
    assert main(["review", str(run), "--check"]) == 1
    out = capsys.readouterr().out
    assert ("/twin/hinf/vertex1/load_angle against trajectories/hinf__twin__vertex1.csv:theta_l: "
            "121 samples in the recording, 101 in the CSV") in out
    assert len(out.splitlines()) == 1


@pytest.mark.parametrize("damage", [
    lambda run: run.rename(run.with_name("elsewhere")),
    lambda run: (run / "scenario.toml").unlink(),
    lambda run: (run / "trajectories" / "hinf__twin__vertex1.csv").write_text("garbage\n"),
    lambda run: (run / "metrics.json").write_text("[]"),
])
def test_a_missing_or_corrupt_run_folder_exits_2_with_a_message(run, capsys, damage):
    damage(run)
    assert main(["review", str(run), "--check"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("belt-twin review: error: ") and "expected" in err
    assert not (run / "session.rrd").exists()


def test_a_corrupt_recording_exits_2(run, capsys):
    (run / "session.rrd").write_bytes(b"not a recording at all")
    assert main(["review", str(run), "--check"]) == 2
    assert "belt-twin review: error: session = " in capsys.readouterr().err


@pytest.mark.parametrize("environ, platform, expected", [
    ({}, "linux", False),
    ({"DISPLAY": ""}, "linux", False),
    ({"DISPLAY": ":0"}, "linux", True),
    ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", True),
    ({}, "darwin", True),
    ({}, "win32", True),
])
def test_display_detection(environ, platform, expected):
    assert has_display(environ, platform) is expected


def test_without_a_display_the_viewer_is_served_on_localhost():
    plan = plan_viewer(Path("/r/session.rrd"), environ={"HOME": "/h"}, platform="linux",
                       viewer="/usr/bin/rerun", web_port=9191, grpc_port=9877)
    assert plan.mode is ViewerMode.WEB
    assert plan.command == ("/usr/bin/rerun", "--serve-web", "--bind", "127.0.0.1", "--port", "9877",
                            "--web-viewer-port", "9191", "/r/session.rrd")
    assert plan.address == "http://127.0.0.1:9191/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9877%2Fproxy"


def test_with_a_display_the_native_viewer_opens_unless_web_is_asked():
    native = plan_viewer(Path("s.rrd"), environ={"DISPLAY": ":1"}, platform="linux", viewer="rerun")
    assert native.mode is ViewerMode.NATIVE and native.command == ("rerun", "s.rrd")
    assert native.address is None
    web = plan_viewer(Path("s.rrd"), environ={"DISPLAY": ":1"}, platform="linux", viewer="rerun",
                      web=True)
    assert web.mode is ViewerMode.WEB and "127.0.0.1" in web.command


def test_no_viewer_or_a_bad_port_is_a_parameter_error():
    with pytest.raises(ParameterError, match="rerun"):
        plan_viewer(Path("s.rrd"), environ={}, platform="linux", viewer=None)
    with pytest.raises(ParameterError) as err:
        plan_viewer(Path("s.rrd"), environ={}, platform="linux", viewer="rerun", web_port=70000)
    assert err.value.name == "--web-port"


def test_a_video_rendered_after_the_recording_makes_it_stale(tmp_path):
    from twin.commands.review import stale_videos

    recording = tmp_path / "session.rrd"
    recording.write_bytes(b"RRF2")
    (tmp_path / "video").mkdir()
    video = tmp_path / "video" / "hinf__twin__vertex1.mp4"
    video.write_bytes(b"")
    os.utime(recording, (1_000_000, 1_000_000))
    os.utime(video, (1_000_100, 1_000_100))
    assert stale_videos(tmp_path, recording) == [video]
    os.utime(recording, (1_000_200, 1_000_200))
    assert stale_videos(tmp_path, recording) == []


def test_the_viewer_writes_no_colour_escapes_to_a_file_or_pipe():
    from twin.commands.review import viewer_environment

    piped = viewer_environment({"PATH": "/bin"}, terminal=False)
    assert piped["NO_COLOR"] == "1" and piped["RUST_LOG_STYLE"] == "never" and piped["PATH"] == "/bin"
    assert "NO_COLOR" not in viewer_environment({"PATH": "/bin"}, terminal=True)
