"""Writing ``session.rrd`` and its blueprint: every logging call of the review."""

from __future__ import annotations

import math
import os
import uuid
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import rerun as rr

from twin.errors import ParameterError
from twin.presentation.palette import controller_rgb
from twin.review.blueprint import session_blueprint
from twin.review.documents import _flatten, _property_name, summary_markdown
from twin.review.inputs import (APPLICATION_ID, REFERENCE_ENTITY, REPORT_ENTITY, SIGNALS, SUMMARY_ENTITY,
                                TIMELINE, ReviewInputs, _part, mechanism_entity, mismatch_entity,
                                read_inputs, run_entity)
from twin.review.mechanism import (_PLURAL, Mechanism, Shape, _axis_quaternions, _rotate, joint_angles,
                                   load_mechanism)
from twin.review.mismatch import Mismatch, mismatches
from twin.runs.folder import SESSION_FILE, RunKey
from twin.scenario import scenario_to_dict
from twin.scenario.tomlio import temp_path_beside

_REFERENCE_COLOUR = (190, 190, 190)


# --------------------------------------------------------------------------- colours


controller_colour = controller_rgb  # RGB, as Rerun takes it


# --------------------------------------------------------------------------- writing


#: Poses of the 3D mechanism per second of simulated time: smooth motion in the viewer (a video
#: plays at 30 frames/s) at a twentieth of the samples of the 1 kHz trajectories. The plotted
#: signals are logged at their full rate, as in the CSVs.
POSE_RATE_HZ = 50.0


def pose_samples(t: np.ndarray, rate: float = POSE_RATE_HZ) -> np.ndarray:
    """Indices of the samples of ``t`` that the mechanism's poses are logged at: every
    ``1/rate`` s or, where the samples are sparser, every sample; the first and the last always."""
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ParameterError("pose_rate", rate, "a rate in 1/s > 0")
    if len(t) < 2:
        return np.arange(len(t))
    stride = max(1, int(round(1.0 / (rate * float(np.median(np.diff(t)))))))
    index = np.arange(0, len(t), stride)
    return index if index[-1] == len(t) - 1 else np.append(index, len(t) - 1)


def write_session(run_dir: str | Path, *, out: str | Path | None = None,
                  title: str | None = None, pose_rate: float = POSE_RATE_HZ) -> Path:
    """Write the Rerun recording of a run folder and its blueprint.

    Parameters
    ----------
    run_dir
        A run folder (docs/run-folder.md): ``scenario.toml`` and ``trajectories/*.csv``
        at least; ``controllers.json``, ``metrics.json``, ``figures/*.png``,
        ``report.md`` and ``video/*.mp4`` are used when present.
    out
        The recording to write; ``run_dir/session.rrd`` by default. The
        blueprint goes beside it with the suffix ``.rbl``.
    title
        The run's name in the viewer and the summary; the folder's name by
        default (pass the final name when writing into a partial folder).
    pose_rate
        Poses of the 3D mechanism per second of simulated time
        (:data:`POSE_RATE_HZ`); the signals are logged at every sample.

    Returns
    -------
    Path
        The recording written. Both files are written to a temporary file in
        the same folder first and renamed, so a crash leaves no half file.

    Raises
    ------
    ParameterError
        A missing or corrupt run folder (names the file and what was
        expected); Rerun logging disabled by the ``RERUN`` environment variable.
    """
    pose_samples(np.array([0.0, 1.0]), pose_rate)  # refuse a bad rate before any work
    folder = read_inputs(run_dir)
    out = Path(out) if out is not None else folder.path / SESSION_FILE
    if not out.parent.is_dir():
        raise ParameterError("out", str(out), "a path in an existing folder")
    title = title if title is not None else folder.path.resolve().name
    mechanism = load_mechanism() if any(k.plant_kind == "twin" for k in folder.trajectories) else None
    deltas = mismatches(folder)
    cameras = _camera_entities(folder)
    blueprint = session_blueprint(folder, deltas=deltas, mechanism=mechanism is not None,
                                  cameras=cameras)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    if not rr.is_enabled(rec):
        raise ParameterError("RERUN", os.environ.get("RERUN"),
                             "unset or on (Rerun logging is off: the recording would be empty)")
    rbl = out.with_suffix(".rbl")
    tmp_rrd, tmp_rbl = temp_path_beside(out), temp_path_beside(rbl)
    try:
        rec.save(tmp_rrd, default_blueprint=blueprint)
        try:
            _log_folder(rec, folder, title=title, deltas=deltas, mechanism=mechanism,
                        cameras=cameras, pose_rate=pose_rate)
        finally:
            rec.flush()
            rec.disconnect()
        blueprint.save(APPLICATION_ID, tmp_rbl)
        os.replace(tmp_rbl, rbl)
        os.replace(tmp_rrd, out)
    finally:
        tmp_rrd.unlink(missing_ok=True)
        tmp_rbl.unlink(missing_ok=True)
    return out


def _log_folder(rec: rr.RecordingStream, folder: ReviewInputs, *, title: str,
                deltas: tuple[Mismatch, ...],
                mechanism: Mechanism | None, cameras: Mapping[Path, str], pose_rate: float) -> None:
    rec.send_recording_name(f"belt-twin {title} (scenario {folder.scenario.name})")
    _log_properties(rec, folder)
    _log_documents(rec, folder, deltas, title=title)
    _log_series(rec, folder, deltas)
    if mechanism is not None:
        _log_mechanism(rec, folder, mechanism, pose_rate=pose_rate)
    for video, entity in cameras.items():
        _log_video(rec, video, entity)
    for png in folder.figures:
        rec.log(f"/figures/{_part(png.stem)}",
                rr.EncodedImage(contents=png.read_bytes(), media_type="image/png"),
                static=True, strict=True)


def _columns(times: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(TIMELINE, duration=times)]


def _log_series(rec: rr.RecordingStream, folder: ReviewInputs, deltas: tuple[Mismatch, ...]) -> None:
    names = folder.controller_names
    keys = folder.keys()
    longest = max(keys, key=lambda k: (len(folder.trajectories[k]), -keys.index(k)))
    ref = folder.trajectories[longest]
    rec.log(REFERENCE_ENTITY, rr.SeriesLines(colors=[_REFERENCE_COLOUR], names=["reference"],
                                             widths=[1.0]), static=True, strict=True)
    rec.send_columns(REFERENCE_ENTITY, _columns(ref.t), rr.Scalars.columns(scalars=ref.ref),
                     strict=True)
    for key in keys:
        traj = folder.trajectories[key]
        colour = controller_colour(key.controller, sorted(names).index(key.controller))
        label = f"{key.controller} {key.plant_kind}"
        if key.plant_kind == "twin":
            style = rr.SeriesLines(colors=[colour], names=[label], widths=[1.5])
        else:
            style = rr.SeriesPoints(colors=[colour], names=[label], markers=["circle"],
                                    marker_sizes=[1.0])
        index = _columns(traj.t)
        for s in SIGNALS:
            entity = run_entity(key, s.column)
            rec.log(entity, style, static=True, strict=True)
            rec.send_columns(entity, index, rr.Scalars.columns(scalars=getattr(traj, s.column)),
                             strict=True)
    for m in deltas:
        colour = controller_colour(m.controller, sorted(names).index(m.controller))
        style = rr.SeriesLines(colors=[colour], names=[f"{m.controller} twin - reduced"],
                               widths=[1.5])
        index = _columns(m.t)
        for s in SIGNALS:
            entity = mismatch_entity(m.controller, m.case, s.column)
            rec.log(entity, style, static=True, strict=True)
            rec.send_columns(entity, index, rr.Scalars.columns(scalars=m.values[s.column]),
                             strict=True)


def _log_mechanism(rec: rr.RecordingStream, folder: ReviewInputs, mech: Mechanism, *,
                   pose_rate: float) -> None:
    """Per case, the twin run of each controller moves one copy of the mechanism (posed at
    ``pose_rate`` per second, :func:`pose_samples`); the copies stand side by side along y,
    ``extent`` apart, labelled with the controller."""
    tr = folder.scenario.plant.transmission
    rec.log("/mechanism", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)
    for case in folder.cases:
        twins = [c for c in folder.controller_names if RunKey(c, "twin", case) in folder.trajectories]
        for i, controller in enumerate(twins):
            root = mechanism_entity(case, controller)
            rec.log(root, rr.Transform3D(translation=[0.0, i * mech.extent, 0.0]), static=True,
                    strict=True)
            rec.log(f"{root}/label", rr.Points3D([[0.0, 0.0, mech.top + 0.03]], radii=[0.0],
                                                 labels=[controller], show_labels=True),
                    static=True, strict=True)
            _log_shapes(rec, f"{root}/frame", mech.fixed)
            traj = folder.trajectories[RunKey(controller, "twin", case)]
            keep = pose_samples(traj.t, pose_rate)
            angles = {joint: a[keep] for joint, a in joint_angles(traj, g_di=tr.g_di, g_il=tr.g_il).items()}
            index = _columns(traj.t[keep])
            frames: dict[str | None, str] = {None: root}  # body -> entity its children hang from
            for link in mech.links:
                body = f"{frames[link.parent]}/{link.name}"
                rec.log(body, rr.Transform3D(translation=list(link.pos), quaternion=list(link.quat)),
                        static=True, strict=True)
                moving = body
                if link.joint is not None and link.joint in angles:
                    moving = f"{body}/{_part(link.joint)}"
                    q = _axis_quaternions(link.joint_axis, angles[link.joint])
                    anchor = np.asarray(link.joint_pos)
                    columns = {"quaternion": q}
                    if np.any(anchor != 0.0):  # rotation about the anchor, not the body origin
                        columns["translation"] = anchor - _rotate(q, anchor)
                    rec.send_columns(moving, index, rr.Transform3D.columns(**columns), strict=True)
                frames[link.name] = moving
                _log_shapes(rec, f"{moving}/geoms", link.shapes)


def _camera_entities(folder: ReviewInputs) -> dict[Path, str]:
    """Entity of each video: under its case and controller when named like a twin trajectory."""
    out = {}
    for video in folder.videos:
        try:
            key = RunKey.from_stem(video.stem)
        except ParameterError:
            key = None
        out[video] = (f"/camera/{key.case}/{key.controller}" if key is not None
                      else f"/camera/{_part(video.stem)}")
    return out


def _log_video(rec: rr.RecordingStream, path: Path, entity: str) -> None:
    name = path.relative_to(path.parent.parent) if path.parent.name == "video" else path.name
    try:
        asset = rr.AssetVideo(contents=path.read_bytes(), media_type="video/mp4")
        stamps = np.asarray(asset.read_frame_timestamps_nanos(), dtype=np.int64)
    except (OSError, RuntimeError, ValueError) as err:
        raise ParameterError(str(name), str(path), f"a readable MP4 video ({err})") from None
    if stamps.size == 0:
        raise ParameterError(str(name), str(path), "an MP4 video with at least one frame")
    rec.log(entity, asset, static=True, strict=True)
    rec.send_columns(entity, [rr.TimeColumn(TIMELINE, duration=stamps.astype("timedelta64[ns]"))],
                     rr.VideoFrameReference.columns_nanos(stamps), strict=True)


def _log_properties(rec: rr.RecordingStream, folder: ReviewInputs) -> None:
    values: dict = {}
    _flatten(scenario_to_dict(folder.scenario), "", values)
    rec.send_property("scenario", rr.AnyValues(**values))
    for name, record in folder.controllers.items():
        values = {}
        _flatten(dict(record), "", values)
        if values:
            rec.send_property(_property_name(f"controller_{name}"), rr.AnyValues(**values))
    by_controller: dict[str, dict] = {}
    for key, m in folder.metrics.items():
        group = by_controller.setdefault(key.controller, {})
        for metric, v in m.to_dict().items():
            group[f"{key.plant_kind}.{key.case}.{metric}"] = math.nan if v is None else v
    for controller, group in by_controller.items():
        rec.send_property(_property_name(f"metrics_{controller}"), rr.AnyValues(**group))


def _log_documents(rec: rr.RecordingStream, folder: ReviewInputs, deltas, *, title: str) -> None:
    rec.log(SUMMARY_ENTITY, rr.TextDocument(summary_markdown(folder, deltas, title=title),
                                            media_type=rr.MediaType.MARKDOWN), static=True,
            strict=True)
    if folder.report is not None:
        rec.log(REPORT_ENTITY, rr.TextDocument(folder.report, media_type=rr.MediaType.MARKDOWN),
                static=True, strict=True)


def _log_shapes(rec: rr.RecordingStream, entity: str, shapes: Iterable[Shape]) -> None:
    """Static geometry of one body frame: one entity per kind of shape."""
    by_kind: dict[str, list[Shape]] = {}
    for shape in shapes:
        by_kind.setdefault(shape.kind, []).append(shape)
    for kind, group in by_kind.items():
        names = [s.name for s in group]
        colours = [s.rgba for s in group]
        quats = [s.quat for s in group]
        if kind == "cylinder":
            arch = rr.Cylinders3D(lengths=[2 * s.size[1] for s in group], radii=[s.size[0] for s in group],
                                  centers=[s.pos for s in group], quaternions=quats, colors=colours,
                                  labels=names, show_labels=False, fill_mode="solid")
        elif kind == "box":
            arch = rr.Boxes3D(half_sizes=[s.size for s in group], centers=[s.pos for s in group],
                              quaternions=quats, colors=colours, labels=names, show_labels=False,
                              fill_mode="solid")
        elif kind == "capsule":  # Rerun's capsule starts at its origin; MuJoCo's is centred
            starts = [np.asarray(s.pos) - _rotate(np.asarray(s.quat), [0.0, 0.0, s.size[1]])
                      for s in group]
            arch = rr.Capsules3D(lengths=[2 * s.size[1] for s in group], radii=[s.size[0] for s in group],
                                 translations=starts, quaternions=quats, colors=colours, labels=names,
                                 show_labels=False, fill_mode="solid")
        else:
            arch = rr.Ellipsoids3D(half_sizes=[[s.size[0]] * 3 for s in group],
                                   centers=[s.pos for s in group], colors=colours, labels=names,
                                   show_labels=False, fill_mode="solid")
        rec.log(f"{entity}/{_PLURAL[kind]}", arch, static=True, strict=True)
