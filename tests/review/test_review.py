"""The Rerun session of a run folder: read back with rerun.chunk.RrdReader, it holds the run.

Every test runs with HOME pointed at an empty temporary folder and the
working directory in another one; no display, no network.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
from rerun.chunk import RrdReader

from test_review_folder import make_run_folder
from twin import review
from twin.errors import ParameterError
from twin.review import (APPLICATION_ID, REFERENCE_ENTITY, SIGNALS, SUMMARY_ENTITY, inspect_session,
                         mismatch_entity, run_entity, write_session)
from twin.runs.folder import RunKey
from twin.runs.trajectory import read_trajectory

T_TOL = 1e-9  # s: the timeline stores whole nanoseconds


@pytest.fixture
def run(tmp_path, isolated):
    return make_run_folder(tmp_path / "runs")


def read_scalars(rrd) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every scalar series of a recording: entity -> (t in s, values), sorted by time."""
    parts: dict[str, list] = {}
    for ch in RrdReader(rrd).store().stream():
        if ch.is_static:
            continue
        batch = ch.to_record_batch()
        if "Scalars:scalars" not in batch.schema.names:
            continue
        t = batch.column("time").cast("int64").to_numpy() * 1e-9
        v = batch.column("Scalars:scalars").flatten().to_numpy()
        parts.setdefault(ch.entity_path, []).append((t, v))
    out = {}
    for entity, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[entity] = (t[order], v[order])
    return out


def static_components(rrd, entity: str) -> dict:
    """The static components of ``entity``: column name -> last value."""
    out = {}
    for ch in RrdReader(rrd).store().stream():
        if ch.entity_path == entity and ch.is_static:
            batch = ch.to_record_batch()
            for name in batch.schema.names:
                if ":" in name or not name.startswith("rerun."):
                    out[name] = batch.column(name).to_pylist()[-1]
    return out


def properties(rrd) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for ch in RrdReader(rrd).store().stream():
        if ch.entity_path.startswith("/__properties/"):
            batch = ch.to_record_batch()
            out.setdefault(ch.entity_path.removeprefix("/__properties/"), {}).update(
                {n: batch.column(n).to_pylist()[-1] for n in batch.schema.names
                 if not n.startswith("rerun.")})
    return out


def trajectories(run):
    return {RunKey.from_stem(f.stem): read_trajectory(f) for f in (run / "trajectories").glob("*.csv")}


def test_every_trajectory_column_is_a_series_equal_to_its_csv(run):
    rrd = write_session(run)
    assert rrd == run / "session.rrd"
    series = read_scalars(rrd)
    trajs = trajectories(run)
    assert len(trajs) == 8
    for key, traj in trajs.items():
        for s in SIGNALS:
            t, v = series[run_entity(key, s.column)]
            assert v.size == len(traj), (key, s.column)
            np.testing.assert_allclose(t, traj.t, rtol=0, atol=T_TOL)
            np.testing.assert_array_equal(v, getattr(traj, s.column))  # float64 both ways
    # the reference comes from the longest record (the reduced model at 0.5 ms)
    t, v = series[REFERENCE_ENTITY]
    longest = trajs[RunKey("hinf", "reduced", "vertex4")]
    assert v.size == len(longest) == 241
    np.testing.assert_array_equal(v, longest.ref)
    assert math.isclose(v[0], math.pi / 2)


def test_mismatch_is_twin_minus_reduced_on_the_twin_grid(run):
    rrd = write_session(run)
    series = read_scalars(rrd)
    trajs = trajectories(run)
    for controller in ("hinf", "robust_lq"):
        twin, red = trajs[RunKey(controller, "twin", "vertex1")], trajs[RunKey(controller, "reduced", "vertex1")]
        for s in SIGNALS:  # same instants: the plain difference
            t, v = series[mismatch_entity(controller, "vertex1", s.column)]
            np.testing.assert_allclose(t, twin.t, rtol=0, atol=T_TOL)
            np.testing.assert_array_equal(v, getattr(twin, s.column) - getattr(red, s.column))
        twin, red = trajs[RunKey(controller, "twin", "vertex4")], trajs[RunKey(controller, "reduced", "vertex4")]
        assert len(red) == 2 * len(twin) - 1  # the reduced model at twice the rate
        t, v = series[mismatch_entity(controller, "vertex4", "theta_l")]
        assert v.size == len(twin)
        # every twin instant is a reduced instant too: the interpolation is exact there
        np.testing.assert_allclose(v, twin.theta_l - red.theta_l[::2], rtol=0, atol=1e-12)
        assert np.max(np.abs(v)) > 1e-4  # the dead zone makes a visible difference


def test_recording_holds_application_blueprint_and_rbl(run):
    rrd = write_session(run)
    reader = RrdReader(rrd)
    (recording,) = reader.recordings()
    assert recording.application_id == APPLICATION_ID
    (blueprint,) = reader.blueprints()
    assert blueprint.application_id == APPLICATION_ID
    rbl = RrdReader(run / "session.rbl")
    assert [b.application_id for b in rbl.blueprints()] == [APPLICATION_ID]
    summary = inspect_session(rrd)
    assert summary.has_blueprint
    views = {v.name: v for v in summary.views}
    for case in ("vertex1", "vertex4"):
        load = views[f"load angle: twin, reduced, reference (rad), {case}"]
        assert load.kind == "TimeSeries"
        wanted = {REFERENCE_ENTITY} | {run_entity(RunKey(c, p, case), "theta_l")
                                       for c in ("hinf", "robust_lq") for p in ("twin", "reduced")}
        assert wanted <= {q.lstrip("+ ").strip() for q in load.contents}
        for title, column in (("input torque (N m)", "tau"),
                              ("backlash angle (load side) (rad)", "backlash_angle"),
                              ("drive LuGre friction (N m)", "friction_d"),
                              ("load LuGre friction (N m)", "friction_l")):
            contents = {q.lstrip("+ ").strip() for q in views[f"{title}, {case}"].contents}
            assert run_entity(RunKey("hinf", "twin", case), column) in contents
            assert run_entity(RunKey("robust_lq", "reduced", case), column) in contents
        contents = {q.lstrip("+ ").strip()
                    for q in views[f"load angle mismatch twin - reduced (rad), {case}"].contents}
        assert contents == {mismatch_entity(c, case, "theta_l") for c in ("hinf", "robust_lq")}
    docs = [v for v in summary.views if v.kind == "TextDocument" and v.origin == SUMMARY_ENTITY]
    assert len(docs) == 2  # one per case tab


def test_series_are_styled_one_colour_per_controller_solid_twin_points_reduced(run):
    rrd = write_session(run)
    colours = {}
    for controller in ("hinf", "robust_lq"):
        twin = static_components(rrd, run_entity(RunKey(controller, "twin", "vertex1"), "theta_l"))
        red = static_components(rrd, run_entity(RunKey(controller, "reduced", "vertex4"), "tau"))
        assert twin["SeriesLines:names"] == [f"{controller} twin"]
        assert red["SeriesPoints:names"] == [f"{controller} reduced"]
        assert twin["SeriesLines:colors"] == red["SeriesPoints:colors"]
        colours[controller] = twin["SeriesLines:colors"][0]
    # packed RGBA of the figures' palette: hinf #1f77b4, robust_lq #d62728
    assert colours == {"hinf": 0x1F77B4FF, "robust_lq": 0xD62728FF}


def test_review_imports_no_plotting_library():
    """The review must not pull in matplotlib (a second of import and a font cache in $HOME)."""
    import subprocess
    import sys

    code = "import sys, twin.review; print('matplotlib' in sys.modules)"
    from support.checkout import checkout_env

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=checkout_env())
    assert out.stdout.strip() == "False"


def test_properties_hold_parameters_gains_gamma_and_metrics(run):
    rrd = write_session(run)
    props = properties(rrd)
    assert props["scenario"]["plant.K_L"] == [8.45]
    assert props["scenario"]["plant.backlash"] == [0.021]
    assert props["scenario"]["name"] == ["synthetic"]
    controllers = json.loads((run / "controllers.json").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    for name, record in controllers.items():
        p = props[f"controller_{name}"]
        assert p["objective"] == [record["objective"]]
        assert p["K"] == [v for row in record["K"] for v in row]
        assert p["K.shape"] == [1, 5]
        assert p["solver_status"] == ["optimal"]
        m = props[f"metrics_{name}"]
        for plant, cases in metrics[name].items():
            for case, values in cases.items():
                for metric, value in values.items():
                    got = m[f"{plant}.{case}.{metric}"][0]
                    assert (math.isnan(got) if value is None else got == value), (plant, case, metric)


def test_summary_document_has_scenario_and_metric_table(run):
    rrd = write_session(run)
    text = static_components(rrd, SUMMARY_ENTITY)["TextDocument:text"][0]
    assert static_components(rrd, SUMMARY_ENTITY)["TextDocument:media_type"] == ["text/markdown"]
    metrics = json.loads((run / "metrics.json").read_text())
    assert "scenario `synthetic`" in text
    assert "| K_L | 8.45 | N m/rad |" in text
    for controller, plants in metrics.items():
        for plant, cases in plants.items():
            for case, values in cases.items():
                assert (f"| {controller} | {plant} | {case} | " + " | ".join(
                    "n/a" if v is None else f"{v:.4g}" for v in values.values()) + " |") in text
    report = static_components(rrd, review.REPORT_ENTITY)["TextDocument:text"][0]
    assert report == (run / "report.md").read_text()


def test_nothing_is_written_outside_the_run_folder(run, isolated):
    home, cwd = isolated
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    write_session(run)
    write_session(run)  # rewriting replaces, leaves nothing behind either
    after = sorted(p.relative_to(run) for p in run.rglob("*"))
    assert sorted(set(after) - set(before)) == [type(after[0])("session.rbl"),
                                                 type(after[0])("session.rrd")]
    assert list(home.iterdir()) == [] and list(cwd.iterdir()) == []


def test_a_failure_while_logging_leaves_the_old_recording(run, monkeypatch):
    rrd = write_session(run)
    old = rrd.read_bytes()

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(review.session, "_log_series", broken)  # where write_session looks it up
    with pytest.raises(RuntimeError, match="disk full"):
        write_session(run)
    assert rrd.read_bytes() == old
    assert sorted(p.name for p in run.iterdir() if p.name.startswith(".")) == [".belt-twin-run"]


def test_rerun_disabled_is_refused_not_written_empty(run, monkeypatch):
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(ParameterError, match="RERUN"):
        write_session(run)
    assert not (run / "session.rrd").exists()


def test_inspect_counts_samples_and_time_range(run):
    summary = inspect_session(write_session(run))
    assert summary.application_id == APPLICATION_ID
    twin = summary.entity(run_entity(RunKey("hinf", "twin", "vertex1"), "theta_l"))
    assert twin.samples == 121 and twin.static
    assert twin.time_range == pytest.approx((0.0, 0.12), abs=T_TOL)
    assert summary.entity(run_entity(RunKey("hinf", "reduced", "vertex4"), "tau")).samples == 241
    assert summary.time_range == pytest.approx((0.0, 0.12), abs=T_TOL)
    assert summary.entity(SUMMARY_ENTITY).samples == 0
    assert {"scenario", "controller_hinf", "metrics_robust_lq"} <= set(summary.properties)
    text = summary.format()
    assert "application belt_twin" in text and "time range: 0 .. 0.12 s" in text
    assert "/twin/hinf/vertex1/load_angle  samples=121  0 .. 0.12 s" in text


@pytest.mark.parametrize("damage, name", [
    (lambda run: (run / "scenario.toml").unlink(), "run_dir"),
    (lambda run: (run / "scenario.toml").write_text("plant = 3\n"), "plant"),
    (lambda run: [f.unlink() for f in (run / "trajectories").iterdir()], "run_dir"),
    (lambda run: (run / "trajectories" / "hinf__twin__vertex1.csv").write_text("t,ref\n0,1\n"),
     "trajectory"),
    (lambda run: (run / "trajectories" / "hinf__twin__vertex1.csv").write_text(
        (run / "trajectories" / "hinf__twin__vertex1.csv").read_text().replace("0.001,", "x,", 1)),
     "trajectory"),
    (lambda run: (run / "trajectories" / "hinf__twin__vertex1.csv").rename(
        run / "trajectories" / "hinf_twin_nominal.csv"), "trajectory"),
    (lambda run: (run / "metrics.json").write_text("{not json"), "metrics"),
    (lambda run: (run / "controllers.json").write_text("[1, 2]"), "controllers"),
])
def test_a_corrupt_run_folder_names_the_problem(run, damage, name):
    damage(run)
    with pytest.raises(ParameterError) as err:
        write_session(run)
    assert err.value.name == name
    assert not (run / "session.rrd").exists()


def test_a_missing_run_folder_is_refused(tmp_path, isolated):
    with pytest.raises(ParameterError, match="an existing run folder"):
        write_session(tmp_path / "nowhere")


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_an_rrd_that_is_not_one_is_refused(run):
    good = write_session(run).read_bytes()
    bad = run / "bad.rrd"
    cuts = [len(good) * k // 8 for k in range(1, 8)] + [len(good) - 1]
    for payload in [b"RRF2 but not really a recording" * 10] + [good[:n] for n in cuts]:
        bad.write_bytes(payload)  # garbage, and a recording cut short (no footer)
        with pytest.raises(ParameterError) as err:
            inspect_session(bad)
        assert err.value.name == "session" and "a readable .rrd" in err.value.expected
    with pytest.raises(ParameterError, match="an .rrd with a recording"):
        inspect_session(run / "session.rbl")  # a blueprint alone
    with pytest.raises(ParameterError, match="an existing .rrd file"):
        inspect_session(run / "missing.rrd")


def _tiny_mp4(n_frames: int, fps: int) -> bytes:
    """An H.264 MP4 of ``n_frames`` 32x32 frames made with PyAV (its own FFmpeg)."""
    import av

    buf = io.BytesIO()
    with av.open(buf, mode="w", format="mp4") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = 32, 32, "yuv420p"
        for i in range(n_frames):
            frame = av.VideoFrame.from_ndarray(np.full((32, 32, 3), 20 * i, np.uint8), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return buf.getvalue()


def test_a_video_in_the_run_folder_becomes_camera_frames(run):
    (run / "video").mkdir()
    (run / "video" / "hinf__twin__vertex1.mp4").write_bytes(_tiny_mp4(10, 25))
    (run / "overview.mp4").write_bytes(_tiny_mp4(3, 10))
    rrd = write_session(run)
    summary = inspect_session(rrd)
    cam = summary.entity("/camera/vertex1/hinf")
    assert cam.samples == 10 and cam.static
    assert "AssetVideo:blob" in cam.components and "VideoFrameReference:timestamp" in cam.components
    assert cam.time_range == pytest.approx((0.0, 9 / 25), abs=T_TOL)  # presentation time = sim time
    assert summary.entity("/camera/overview").samples == 3
    views = {(v.kind, v.origin) for v in summary.views}
    assert ("2D", "/camera/vertex1/hinf") in views and ("2D", "/camera/overview") in views
    names = [v.name for v in summary.views if v.origin == "/camera/vertex1/hinf"]
    assert names == ["camera vertex1/hinf"]  # only in the vertex1 tab


def test_a_corrupt_video_is_refused(run):
    (run / "video").mkdir()
    (run / "video" / "hinf__twin__vertex1.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42 broken")
    with pytest.raises(ParameterError, match="readable MP4"):
        write_session(run)
    assert not (run / "session.rrd").exists()


def _quaternion_rows(rrd, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, quaternions xyzw) of the temporal transforms of ``entity``."""
    ts, qs = [], []
    for ch in RrdReader(rrd).store().stream():
        if ch.entity_path == entity and not ch.is_static:
            batch = ch.to_record_batch()
            ts.append(batch.column("time").cast("int64").to_numpy() * 1e-9)
            qs.append(np.array([row[0] for row in batch.column("Transform3D:quaternion").to_pylist()]))
    t, q = np.concatenate(ts), np.concatenate(qs)
    order = np.argsort(t, kind="stable")
    return t[order], q[order]


def test_the_mechanism_moves_with_the_twin_trajectory(run):
    import mujoco

    from twin.plant.assets import asset_path

    model = mujoco.MjModel.from_xml_path(str(asset_path("scene.xml")))
    rrd = write_session(run)
    trajs = trajectories(run)
    g_di, g_il = 2.0, 2.0  # ECP 220 default tooth counts 24/12 and 72/36
    for controller in ("hinf", "robust_lq"):
        twin = trajs[RunKey(controller, "twin", "vertex1")]
        root = review.mechanism_entity("vertex1", controller)
        expected = {"drive_disc/drive": twin.theta_d, "idler_hub/idler": twin.theta_d / g_di,
                    "idler_hub/idler/idler_top/slack": -g_il * twin.backlash_angle,
                    "load_disc/load": twin.theta_l}
        dt = float(np.median(np.diff(twin.t)))
        every = max(1, round(1 / (review.POSE_RATE_HZ * dt)))  # the viewer's pose rate, not the CSV's
        keep = sorted(set(range(0, len(twin), every)) | {len(twin) - 1})
        for path, angle in expected.items():
            t, q = _quaternion_rows(rrd, f"{root}/{path}")
            assert q.shape == (len(keep), 4) and len(keep) < len(twin)
            np.testing.assert_allclose(t, twin.t[keep], rtol=0, atol=T_TOL)
            angle = angle[keep]
            np.testing.assert_allclose(q[:, :2], 0.0, atol=1e-7)  # about the hinge axis z
            np.testing.assert_allclose(2 * np.arctan2(q[:, 2], q[:, 3]), angle, rtol=0, atol=2e-6)
    # the static geometry is the compiled model's
    logged = static_components(rrd, f"{review.mechanism_entity('vertex1', 'hinf')}/load_disc/load/geoms/cylinders")
    for name, radius, length in zip(logged["Cylinders3D:labels"], logged["Cylinders3D:radii"],
                                    logged["Cylinders3D:lengths"]):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert model.geom_bodyid[g] == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "load_disc")
        assert radius == pytest.approx(model.geom_size[g][0], rel=1e-6)
        assert length == pytest.approx(2 * model.geom_size[g][1], rel=1e-6)
    caps = static_components(rrd, f"{review.mechanism_entity('vertex1', 'hinf')}/frame/capsules")
    for name, start, quat, length in zip(caps["Capsules3D:labels"], caps["Capsules3D:translations"],
                                         caps["Capsules3D:quaternions"], caps["Capsules3D:lengths"]):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        middle = np.array(start) + review._rotate(np.array(quat), [0.0, 0.0, length / 2])
        np.testing.assert_allclose(middle, model.geom_pos[g], atol=1e-6)  # MuJoCo's centred capsule
    # one copy per controller, side by side
    offsets = [static_components(rrd, review.mechanism_entity("vertex4", c))["Transform3D:translation"][0]
               for c in ("hinf", "robust_lq")]
    assert offsets[1][1] - offsets[0][1] == pytest.approx(model.stat.extent, rel=1e-6)
    views = {(v.kind, v.origin) for v in inspect_session(rrd).views}
    assert ("3D", "/mechanism/vertex1") in views and ("3D", "/mechanism/vertex4") in views


def test_a_diverged_run_is_still_reviewable_with_its_nans(run):
    from twin.runs.trajectory import Trajectory

    csv = run / "trajectories" / "hinf__twin__vertex1.csv"
    data = read_trajectory(csv).as_array()
    data[60:, 2:] = np.nan  # every state and signal lost after t = 0.06 s
    Trajectory.from_array(data).write_csv(csv)
    series = read_scalars(write_session(run))
    t, v = series[run_entity(RunKey("hinf", "twin", "vertex1"), "theta_l")]
    assert v.size == 121 and np.isnan(v[60:]).all() and np.isfinite(v[:60]).all()
    t, v = series[mismatch_entity("hinf", "vertex1", "theta_l")]
    assert np.isnan(v[60:]).all() and np.isfinite(v[:60]).all()


def test_poses_are_logged_at_the_viewers_rate_with_both_ends():
    t = np.arange(0.0, 5.0005, 1e-3)  # a 5 s run at the 1 kHz control rate
    keep = review.pose_samples(t)
    assert len(keep) == 251 and keep[0] == 0 and keep[-1] == len(t) - 1
    np.testing.assert_allclose(np.diff(t[keep]), 1 / review.POSE_RATE_HZ, atol=1e-9)
    assert len(review.pose_samples(t[::50])) == len(t[::50])  # sparser than the rate: every sample
    with pytest.raises(ParameterError, match="pose_rate"):
        review.pose_samples(t, 0.0)
