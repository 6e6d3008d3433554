"""Headless rendering of twin runs (twin.render): the MP4 contract, the picture, the replay.

Every picture check projects a marker's world position through the scene's
camera with MuJoCo's camera parameters (``cam_xpos``, ``cam_xmat``,
``cam_fovy``) and looks for the marker's red where the projection says; the
world position comes from the assets' geometry (``geom_pos``, ``geom_size``,
``body_pos``) turned by the recorded angle about the shaft. Small frames
(160x120 .. 480x360), about a second of trajectory.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import av
import mujoco
import numpy as np
import pytest

from twin.errors import ParameterError
from twin.plant.builder import IdlerModel, build_scenario_twin
from twin.render import (Overlay, StderrProgress, TwinPoser, VideoRenderer, check_fps, check_size,
                         frame_count, parse_size, render_run_videos, render_trajectory_video,
                         resample, video_relpath)
from twin.runs.folder import atomic_run_folder, check_run_folder
from twin.runs.trajectory import Trajectory
from twin.scenario import Effects, Scenario

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("render")

SCENARIO = Scenario()
G_DL = SCENARIO.plant.transmission.g_dl
G_DI = SCENARIO.plant.transmission.g_di
G_IL = SCENARIO.plant.transmission.g_il
ALPHA = SCENARIO.plant.backlash


@pytest.fixture(scope="module", autouse=True)
def headless_env(tmp_path_factory):
    """MUJOCO_GL=egl and a temporary HOME (Mesa's shader cache) for every test here."""
    home = tmp_path_factory.mktemp("home")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MUJOCO_GL", "egl")
        mp.setenv("HOME", str(home))
        mp.setenv("XDG_CACHE_HOME", str(home / ".cache"))
        yield


def sweep(*, seconds=1.0, theta_l0=0.5, theta_l1=-0.6, ref=math.pi / 2) -> Trajectory:
    """A twin trajectory: the load turning linearly from theta_l0 to theta_l1, the drive geared
    to it through the backlash, the backlash swept once across, the torque a ramp over the limit."""
    t = np.arange(0.0, seconds + 5e-4, 1e-3)
    s = t / seconds
    theta_l = theta_l0 + (theta_l1 - theta_l0) * s
    gap = ALPHA * np.sin(2 * np.pi * s)
    zeros = np.zeros_like(t)
    limit = SCENARIO.plant.torque_limit
    return Trajectory(t=t, ref=np.full_like(t, ref), theta_d=G_DL * (theta_l + gap), theta_l=theta_l,
                      omega_d=zeros, omega_l=zeros, tau=limit * (2 * s - 1), backlash_angle=gap,
                      friction_d=zeros, friction_l=zeros)


# --------------------------------------------------------------------------- camera geometry


def project(model, data, camera: str, point, *, width: int, height: int) -> tuple[float, float]:
    """Pixel ``(column, row)`` (row 0 at the top) of world ``point`` seen by ``camera``."""
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    axes = data.cam_xmat[cid].reshape(3, 3)  # columns: camera x (right), y (up), z (backwards)
    p = axes.T @ (np.asarray(point, dtype=float) - data.cam_xpos[cid])
    depth = -p[2]
    assert depth > 0, "point behind the camera"
    f = 0.5 * height / math.tan(math.radians(model.cam_fovy[cid]) / 2)
    return width / 2 + f * p[0] / depth, height / 2 - f * p[1] / depth


def marker_point(model, marker: str, angle: float, *, along: float) -> np.ndarray:
    """World point on the top face of box geom ``marker``, ``along`` of its half-length out from
    its centre, with its body turned by ``angle`` about the vertical shaft (the body's z axis)."""
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, marker)
    local = model.geom_pos[g] + np.array([along * model.geom_size[g][0], 0.0, model.geom_size[g][2]])
    c, s = math.cos(angle), math.sin(angle)
    turned = np.array([c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]])
    shaft = np.zeros(3)  # the body's origin: its frame offsets up to the world (none rotated)
    body = int(model.geom_bodyid[g])
    while body != 0:
        assert np.allclose(model.body_quat[body], [1, 0, 0, 0])
        shaft += model.body_pos[body]
        body = int(model.body_parentid[body])
    return shaft + turned


def is_red(pixels: np.ndarray) -> np.ndarray:
    """The markers' material (rgba 0.85 0.15 0.1) lit: red well above green and blue."""
    p = pixels.astype(int)
    return (p[..., 0] > 90) & (p[..., 0] > 1.8 * p[..., 1]) & (p[..., 0] > 1.8 * p[..., 2])


def red_near(image: np.ndarray, col: float, row: float, radius: int = 3) -> int:
    """Red pixels within ``radius`` px of ``(col, row)``."""
    r, c = int(round(row)), int(round(col))
    window = image[max(0, r - radius):r + radius + 1, max(0, c - radius):c + radius + 1]
    return int(is_red(window).sum())


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def twin():
    return build_scenario_twin(SCENARIO, "vertex1")


@pytest.fixture(scope="module")
def top_renderer(twin):
    with VideoRenderer(twin, camera="top", size=(480, 360)) as renderer:
        yield renderer


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run folder with the scenario and one twin and one reduced trajectory."""
    out = tmp_path_factory.mktemp("runs") / "run"
    with atomic_run_folder(out) as run:
        run.write_scenario(SCENARIO)
        run.write_trajectory(sweep(), controller="hinf", plant_kind="twin", case="vertex1")
        run.write_trajectory(sweep(), controller="hinf", plant_kind="reduced", case="vertex1")
    return out


def decode(path):
    """``(frames as RGB arrays, presentation times in s, stream)`` of an MP4."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames, times = [], []
        for frame in container.decode(stream):
            frames.append(frame.to_ndarray(format="rgb24"))
            times.append(float(frame.pts * stream.time_base))
        info = {"codec": stream.codec_context.name, "pix_fmt": stream.codec_context.pix_fmt,
                "width": stream.codec_context.width, "height": stream.codec_context.height,
                "average_rate": stream.average_rate, "frames": stream.frames}
    return frames, np.array(times), info


# --------------------------------------------------------------------------- the MP4


def test_video_decodes_with_the_expected_frames_size_and_rate(tmp_path):
    out = tmp_path / "v.mp4"
    info = render_trajectory_video(scenario=SCENARIO, case="vertex1", trajectory=sweep(seconds=1.0),
                                   out_path=out, size=(160, 120), fps=20, overlay=True,
                                   title="hinf / twin / nominal")
    frames, times, stream = decode(out)
    assert len(frames) == 21 == info.frames  # t = 0, 0.05, ..., 1.0
    assert frames[0].shape == (120, 160, 3)
    assert (stream["width"], stream["height"]) == (160, 120) == (info.width, info.height)
    assert stream["codec"] == "h264" and stream["pix_fmt"] == "yuv420p"
    assert stream["average_rate"] == 20 and stream["frames"] == 21
    np.testing.assert_allclose(times, np.arange(21) / 20, atol=1e-6)  # simulated time from 0
    assert info.fps == 20.0 and info.seconds == pytest.approx(21 / 20)
    assert info.camera == "overview"  # the scene's first camera
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]  # no temporary file left


def test_the_picture_moves_where_the_disc_markers_are(tmp_path, twin):
    traj = sweep(seconds=1.0, theta_l0=0.5, theta_l1=-0.6)
    out = tmp_path / "top.mp4"
    size = (320, 240)
    render_trajectory_video(scenario=SCENARIO, case="vertex1", trajectory=traj, out_path=out,
                            camera="top", size=size, fps=10, overlay=False)
    frames, _, _ = decode(out)
    first, last = frames[0].astype(int), frames[-1].astype(int)
    moved = np.abs(first - last).max(axis=2) > 40

    poser = TwinPoser(twin)
    m, d = poser.physics.mj_model, poser.physics.mj_data
    checks = []
    for k, when in ((0, 0), (-1, -1)):
        theta_d, theta_l = traj.theta_d[when], traj.theta_l[when]
        poser.pose(theta_d=theta_d, theta_l=theta_l, backlash_angle=traj.backlash_angle[when])
        for marker, angle, along in (("drive_disc_marker", theta_d, 0.7),
                                     ("load_pulley_marker", theta_l, 0.7)):
            col, row = project(m, d, "top", marker_point(m, marker, angle, along=along),
                               width=size[0], height=size[1])
            checks.append((marker, k, col, row))
    for marker, k, col, row in checks:
        r, c = int(round(row)), int(round(col))
        assert moved[r - 3:r + 4, c - 3:c + 4].any(), f"{marker} (frame {k}) at {col:.0f},{row:.0f}"
    # Nothing else changes: the floor at the image corners and the shafts' static frame.
    for rows, cols in ((slice(0, 20), slice(0, 20)), (slice(-20, None), slice(-20, None))):
        assert np.abs(first[rows, cols] - last[rows, cols]).mean() < 3.0
    assert moved.mean() < 0.05  # the markers are small: most of the picture is still


@pytest.mark.parametrize("camera", ["top", "overview"])
def test_a_known_pose_puts_the_markers_where_the_camera_projects_them(twin, camera):
    size = (480, 360)
    with VideoRenderer(twin, camera=camera, size=size) as renderer:
        m, d = renderer.physics.mj_model, renderer.physics.mj_data
        # Angles with the markers on the camera's side of the shafts (nothing in front of them).
        for theta_d, theta_l in ((-1.2, -0.3), (-0.4, -1.3)):
            image = renderer.frame(theta_d=theta_d, theta_l=theta_l, backlash_angle=0.0)
            for marker, angle, other in (("drive_disc_marker", theta_d, theta_d + math.pi / 2),
                                         ("load_pulley_marker", theta_l, theta_l + math.pi / 2)):
                here = project(m, d, camera, marker_point(m, marker, angle, along=0.7),
                               width=size[0], height=size[1])
                away = project(m, d, camera, marker_point(m, marker, other, along=0.7),
                               width=size[0], height=size[1])
                assert red_near(image, *here) >= 2, f"{marker} not at {here} ({camera})"
                assert red_near(image, *away) == 0, f"{marker} also at {away} ({camera})"


def test_the_slack_pulley_turns_by_the_backlash_angle():
    """The 36-tooth pulley sits at idler + slack = theta_d/g_di - g_il * backlash_angle.

    The paper's gap turns the pulley by 2.4 degrees, too little to tell a sign at this size;
    with a 0.2 rad half gap the two signs put its marker 0.8 rad apart."""
    wide = dataclasses.replace(SCENARIO, plant=dataclasses.replace(SCENARIO.plant, backlash=0.2))
    size = (480, 360)
    theta_d = -2.0  # idler hub at -1 rad: the marker clear of the belts
    with VideoRenderer.for_scenario(wide, "vertex1", camera="top", size=size) as renderer:
        m, d = renderer.physics.mj_model, renderer.physics.mj_data
        for gap in (-0.2, 0.2):
            image = renderer.frame(theta_d=theta_d, theta_l=0.0, backlash_angle=gap)
            for angle, red in ((theta_d / G_DI - G_IL * gap, True), (theta_d / G_DI + G_IL * gap, False)):
                at = project(m, d, "top", marker_point(m, "idler_top_marker", angle, along=0.8),
                             width=size[0], height=size[1])
                assert (red_near(image, *at, radius=2) > 0) is red, f"gap {gap}: angle {angle} at {at}"


def test_a_merged_idler_is_turned_for_drawing():
    """Effects off: the idler has no hinge; pose_visuals turns it to theta_d/g_di in the picture."""
    merged = build_scenario_twin(Scenario(effects=Effects.none()), "vertex1")
    assert merged.idler is IdlerModel.MERGED
    size = (480, 360)
    with VideoRenderer(merged, camera="top", size=size) as renderer:
        m, d = renderer.physics.mj_model, renderer.physics.mj_data
        for theta_d in (-2.0, -3.2):
            image = renderer.frame(theta_d=theta_d, theta_l=0.0)
            here = project(m, d, "top", marker_point(m, "idler_top_marker", theta_d / G_DI, along=0.6),
                           width=size[0], height=size[1])
            rest = project(m, d, "top", marker_point(m, "idler_top_marker", 0.0, along=0.6),
                           width=size[0], height=size[1])
            assert red_near(image, *here, radius=2) >= 1, f"merged idler marker not at {here}"
            assert red_near(image, *rest, radius=2) == 0, "merged idler left at rest"


# --------------------------------------------------------------------------- replay


@pytest.mark.parametrize("effects", [
    Effects(),  # compliant drive belt, slack hinge
    Effects(drive_belt_compliance=False),  # rigid drive belt (equality), slack hinge
    Effects(idler_inertia=False, drive_belt_compliance=False, belt_damping=False),  # merged idler, dead zone
    Effects.none(),  # merged idler, engaged
], ids=["compliant", "rigid", "dead_zone", "none"])
def test_the_replayed_pose_reads_back_through_the_twin(effects):
    twin = build_scenario_twin(Scenario(effects=effects), "vertex1")
    poser = TwinPoser(twin)
    physics = poser.physics
    theta_d, theta_l, gap = 1.7, 0.41, -0.6 * ALPHA
    poser.pose(theta_d=theta_d, theta_l=theta_l, backlash_angle=gap)
    assert physics.drive_angle() == theta_d and physics.load_angle() == theta_l
    assert physics.idler_angle() == pytest.approx(theta_d / G_DI, abs=1e-15)
    if twin.idler_backlash > 0:
        assert physics.backlash_angle() == pytest.approx(gap, abs=1e-15)
        # the load belt's stretch is D_alpha(delta) = theta_d/g_dl - theta_l - backlash_angle
        stretch = physics.mj_data.ten_length[physics.ids.load_belt]
        assert stretch == pytest.approx(theta_d / G_DL - theta_l - gap, abs=1e-12)
    if twin.idler is IdlerModel.MERGED:
        hub = mujoco.mj_name2id(physics.mj_model, mujoco.mjtObj.mjOBJ_BODY, "idler_hub")
        half = 0.5 * theta_d / G_DI
        np.testing.assert_allclose(physics.mj_data.xquat[hub],
                                   [math.cos(half), 0, 0, math.sin(half)], atol=1e-12)


def test_frames_are_the_trajectory_interpolated_at_k_over_fps():
    traj = sweep(seconds=1.0)
    samples = resample(traj, 30)
    assert len(samples) == 31 == frame_count(1.0, Fraction(30))
    np.testing.assert_allclose(samples.t, np.arange(31) / 30, rtol=0, atol=1e-12)
    # theta_l is linear in t: interpolation is exact there
    np.testing.assert_allclose(samples.theta_l, 0.5 - 1.1 * samples.t, atol=1e-12)
    np.testing.assert_allclose(samples.tau, np.interp(samples.t, traj.t, traj.tau), atol=0)
    late = Trajectory(**{**traj.columns(), "t": traj.t + 0.25})  # starts at 0.25 s: holds before
    s = resample(late, 10)
    assert len(s) == frame_count(1.25, Fraction(10)) == 13
    assert np.all(s.theta_l[:3] == traj.theta_l[0])
    assert check_fps(29.97) == Fraction(2997, 100) and check_fps(30000 / 1001) == Fraction(30000, 1001)
    assert frame_count(1.0, check_fps(30000 / 1001)) == 30  # 0 .. 29 / 29.97 s
    with pytest.raises(ParameterError, match="trajectory.theta_l"):
        resample(Trajectory(**{**traj.columns(), "theta_l": np.where(traj.t > 0.5, np.nan, 0.0)}), 10)


# --------------------------------------------------------------------------- overlay


def test_overlay_draws_only_its_panel_and_chart_and_the_cursor_follows_time():
    traj = sweep(seconds=1.0)
    samples = resample(traj, 10)
    width, height = 320, 240
    overlay = Overlay(samples, traj, width=width, height=height, torque_limit=0.5, title="t")
    px, py, pw, ph = overlay.panel_box
    cx, cy, cw, ch = overlay.chart_box
    outside = np.ones((height, width), bool)
    outside[py:py + ph, px:px + pw] = False
    outside[cy:cy + ch, cx:cx + cw] = False
    base = np.full((height, width, 3), 200, np.uint8)
    columns = []
    for i in range(len(samples)):
        frame = base.copy()
        overlay.draw(frame, i)
        assert np.array_equal(frame[outside], base[outside])
        assert (frame[py:py + ph, px:px + pw] != 200).any() and (frame[cy:cy + ch, cx:cx + cw] != 200).any()
        col = overlay.cursor_column(i)
        cursor = np.all(frame[cy:cy + ch, col] == 240, axis=1)  # the cursor: a full-height column
        assert cursor.sum() >= ch - 7  # ... but for the load-angle dot on it
        columns.append(col)
    expected = cx + np.round(samples.t / samples.t[-1] * (cw - 1))
    np.testing.assert_array_equal(columns, expected)


def test_overlay_torque_bar_fills_towards_the_sign_and_turns_red_at_the_limit():
    traj = sweep(seconds=1.0)  # tau ramps from -limit to +limit
    samples = resample(traj, 10)
    overlay = Overlay(samples, traj, width=320, height=240, torque_limit=SCENARIO.plant.torque_limit)
    px, py, pw, ph = overlay.panel_box
    mid = px + pw // 2

    def bar_colours(i):
        frame = np.zeros((240, 320, 3), np.uint8)
        overlay.draw(frame, i)
        panel = frame[py:py + ph, px:px + pw].astype(int)
        blue = (panel[..., 2] > 200) & (panel[..., 0] < 140)  # _TORQUE (90, 170, 255)
        red = (panel[..., 0] > 200) & (panel[..., 1] < 110)  # _SATURATED (235, 70, 60)
        cols = np.nonzero(blue.any(axis=0) | red.any(axis=0))[0] + px
        return blue.sum(), red.sum(), cols

    blue, red, cols = bar_colours(0)  # tau = -limit: saturated, left of the middle
    assert red > 0 and blue == 0 and cols.max() <= mid + 1
    blue, red, cols = bar_colours(8)  # tau = +0.6 limit: blue, right of the middle
    assert blue > 0 and red == 0 and cols.min() >= mid - 1
    blue, red, cols = bar_colours(10)  # tau = +limit
    assert red > 0 and cols.min() >= mid - 1


def test_the_same_trajectory_gives_the_same_video(tmp_path, twin):
    traj = sweep(seconds=0.5)
    with VideoRenderer(twin, size=(96, 64)) as renderer:
        first = renderer.render(traj, tmp_path / "a.mp4", fps=10).path.read_bytes()
        again = renderer.render(traj, tmp_path / "b.mp4", fps=10).path.read_bytes()
    with VideoRenderer(twin, size=(96, 64)) as fresh:
        other = fresh.render(traj, tmp_path / "c.mp4", fps=10).path.read_bytes()
    assert first == again == other


# --------------------------------------------------------------------------- atomic, run folder


def test_a_failed_render_leaves_nothing_and_keeps_an_earlier_video(tmp_path, top_renderer):
    out = tmp_path / "v.mp4"

    def fail_at_five(done, total):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        top_renderer.render(sweep(seconds=1.0), out, fps=10, progress=fail_at_five)
    assert list(tmp_path.iterdir()) == []
    out.write_bytes(b"earlier video")
    with pytest.raises(KeyboardInterrupt):
        top_renderer.render(sweep(seconds=1.0), out, fps=10, progress=fail_at_five)
    assert out.read_bytes() == b"earlier video" and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_run_videos_land_where_the_review_logs_them(tmp_path):
    import rerun as rr

    from twin.review import _camera_entities, read_inputs

    out = tmp_path / "run"
    trajectories = {"hinf": sweep(seconds=0.5), "robust_lq": sweep(seconds=0.5, theta_l1=0.9)}
    with atomic_run_folder(out) as run:
        run.write_scenario(SCENARIO)
        for name, traj in trajectories.items():
            run.write_trajectory(traj, controller=name, plant_kind="twin", case="vertex1")
        written = list(render_run_videos(run=run, scenario=SCENARIO, case="vertex1",
                                         trajectories=trajectories, size=(160, 120), fps=12))
    assert written == [("hinf", "video/hinf__twin__vertex1.mp4"),
                       ("robust_lq", "video/robust_lq__twin__vertex1.mp4")]
    assert video_relpath(controller="hinf", case="vertex1") == written[0][1]
    folder = read_inputs(out)
    assert set(_camera_entities(folder).values()) == {"/camera/vertex1/hinf", "/camera/vertex1/robust_lq"}
    # The review takes the video's own timestamps as simulated time: k / fps from 0.
    stamps = rr.AssetVideo(path=out / written[0][1]).read_frame_timestamps_nanos()
    np.testing.assert_allclose(np.asarray(stamps) * 1e-9, np.arange(7) / 12, atol=1e-6)
    assert check_run_folder(out, required_files=("scenario.toml",), min_figures=0).ok


# --------------------------------------------------------------------------- checks, progress


@pytest.mark.parametrize("text, expected", [("640x480", (640, 480)), ("160X120", (160, 120))])
def test_parse_size(text, expected):
    assert parse_size(text) == expected


@pytest.mark.parametrize("bad", ["640", "640x", "x480", "axb", "641x480", "640x479", "30x30",
                                 "8192x480", "-640x480", "640x480x3"])
def test_bad_sizes_are_refused(bad):
    with pytest.raises(ParameterError, match="--size"):
        parse_size(bad)


@pytest.mark.parametrize("bad", [(640,), (640.0, 480), (True, 480), "640x480", None])
def test_bad_size_pairs_are_refused(bad):
    with pytest.raises(ParameterError, match="size"):
        check_size(bad)


@pytest.mark.parametrize("bad", [0, 0.5, 241, float("nan"), float("inf"), True, "30", None])
def test_bad_frame_rates_are_refused(bad):
    with pytest.raises(ParameterError, match="fps"):
        check_fps(bad)


def test_an_unknown_camera_is_refused_with_the_list(twin):
    with pytest.raises(ParameterError, match="one of the scene's cameras: overview, top"):
        VideoRenderer(twin, camera="side", size=(160, 120))


def test_bad_output_paths_are_refused(tmp_path, top_renderer):
    traj = sweep(seconds=0.2)
    for bad, why in ((tmp_path / "v.avi", ".mp4"), (tmp_path / "missing" / "v.mp4", "existing folder")):
        with pytest.raises(ParameterError, match=why):
            top_renderer.render(traj, bad, fps=10)
    assert list(tmp_path.iterdir()) == []


def test_progress_line_counts_frames_and_ends_the_line():
    import io

    stream = io.StringIO()
    progress = StderrProgress("render v.mp4", stream=stream, interval=0.0)
    for done in range(1, 5):
        progress(done, 4)
    text = stream.getvalue()
    assert text.endswith("\rrender v.mp4: 4/4 frames (100 %)\n")
    assert text.count("\r") == 4 and text.count("\n") == 1
