"""Headless video of a twin run: replay a trajectory in MuJoCo's offscreen renderer, encode H.264 MP4.

The twin's recorded trajectory (``trajectories/<controller>__twin__<case>.csv``)
is replayed kinematically: at each video frame the hinges are set from the
recorded columns, ``mj_forward`` poses the bodies, and MuJoCo's offscreen
renderer draws the scene from one of ``assets/scene.xml``'s cameras. Nothing is
re-simulated, so the video shows exactly the run the metrics were computed on.

Replay (the inverse of :class:`twin.physics.TwinPhysics`'s readings, as in
:func:`twin.review.joint_angles`):

- ``drive = theta_d``, ``load = theta_l``;
- ``idler = theta_d / g_di`` (the drive belt's stretch, at most about 1e-3 rad
  at the idler, is not drawn: the trajectory has no idler column);
- ``slack = -g_il * backlash_angle``, so the load belt's stretch is
  ``theta_d/g_dl - theta_l - backlash_angle`` (``D_alpha`` of eq. 11);
- a merged idler (some effects off: no idler hinge) is turned by
  :meth:`~twin.physics.TwinPhysics.pose_visuals`; a dead-zone or engaged
  backlash has no slack hinge, so the gap is not drawn.

Frames are taken at ``t_k = k / fps`` from ``t = 0`` to the last sample
(``floor(t_end fps) + 1`` frames), each signal interpolated linearly from the
trajectory, and stamped with presentation time ``t_k``: the video plays in
real time and its timestamps are simulated time (what :mod:`twin.review`
assumes when it logs ``video/*.mp4`` beside the plots).

Encoding: PyAV (which ships FFmpeg and libx264; no system ffmpeg), H.264
High profile, ``yuv420p``, no B-frames (presentation order = decode order,
first frame at 0), constant quality CRF 20, ``+faststart``. The MP4 is
written to a hidden temporary file beside the output and renamed when
complete: a failed or interrupted render leaves nothing behind.

The optional overlay (drawn with Pillow and numpy onto each frame) shows the
time, the load angle against the reference, the motor torque with a bar over
``+-torque_limit``, and a strip chart of load angle and reference over the
whole run with a cursor at the current frame.

Rendering speed: on a CPU (Mesa's llvmpipe) drawing is the cost, and the
shadow pass is much of it: MuJoCo's default shadow map (``quality/shadowsize``)
is 4096x4096, drawn every frame. The renderer's private copy of the model
uses a 1024x1024 map (:data:`SHADOW_SIZE`; no visible difference at video
sizes, about twice as fast) and leaves the floor's reflection out unless
``reflections=True`` (a second pass of the scene for a faint mirror image).
Anti-aliasing (the model's ``offsamples``) stays.

OpenGL: the backend is ``MUJOCO_GL`` when set, else the first of EGL and
OSMesa that renders (:func:`twin.gl_backend.ensure_backend`), and the renderer
creates that backend's GL context itself, so the choice holds however
``mujoco`` was imported. ``mujoco``, PyAV and Pillow are imported only when
a video is made: importing this module is cheap.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator, Mapping, TextIO

import numpy as np

from twin.errors import ParameterError
from twin.gl_backend import GLBackend, context_error, create_context, ensure_backend
from twin.tomlio import temp_path_beside
from twin.trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from twin.builder import TwinModel
    from twin.scenario import Scenario

DEFAULT_SIZE = (640, 480)  # width, height (px)
DEFAULT_FPS = 30.0
MIN_SIDE, MAX_SIDE = 32, 4096  # px per side; even numbers only (yuv420p halves both)
MAX_FPS = 240.0
VIDEO_CODEC = "libx264"
PIXEL_FORMAT = "yuv420p"
ENCODER_OPTIONS = {"crf": "20", "preset": "fast", "bf": "0", "profile": "high"}
SHADOW_SIZE = 1024  # px, shadow map of the renderer's model copy (MuJoCo's default 4096)
ProgressCallback = Callable[[int, int], None]  # (frames done, frames in all)


# --------------------------------------------------------------------------- paths, checks


def video_relpath(*, controller: str, case: str) -> str:
    """Where a twin run's video goes in its run folder: ``video/<controller>__twin__<case>.mp4``.

    The name :mod:`twin.review` files under ``/camera/<case>/<controller>``.
    """
    from twin.runfolder import VIDEO_DIR, RunKey

    return f"{VIDEO_DIR}/{RunKey(controller, 'twin', case).stem}.mp4"


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` to ``(640, 480)``; :class:`ParameterError` naming ``--size`` otherwise."""
    parts = str(text).lower().split("x")
    try:
        if len(parts) != 2:
            raise ValueError
        size = int(parts[0]), int(parts[1])
    except ValueError:
        raise ParameterError("--size", text, "WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    return check_size(size, name="--size")


def check_size(size, *, name: str = "size") -> tuple[int, int]:
    """``(width, height)`` as ints: even, each in ``[MIN_SIDE, MAX_SIDE]``."""
    try:
        width, height = size
    except (TypeError, ValueError):
        raise ParameterError(name, size, "a pair (width, height) in pixels") from None
    for value in (width, height):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                or not MIN_SIDE <= value <= MAX_SIDE or value % 2:
            shown = f"{width}x{height}" if name == "--size" else size
            raise ParameterError(name, shown, f"even width and height in {MIN_SIDE}..{MAX_SIDE} px "
                                              "(H.264 in yuv420p needs even sides), e.g. 640x480")
    return int(width), int(height)


def check_fps(fps, *, name: str = "fps") -> Fraction:
    """The frame rate in ``1..MAX_FPS`` as a fraction (``30000/1001`` stays it, ``29.97`` is ``2997/100``)."""
    if isinstance(fps, bool) or not isinstance(fps, (int, float, Fraction, np.integer, np.floating)) \
            or not math.isfinite(fps) or not 1.0 <= fps <= MAX_FPS:
        raise ParameterError(name, fps, f"a frame rate in 1..{MAX_FPS:g} frames per second")
    return Fraction(fps).limit_denominator(1001)


def check_out_path(path, *, name: str = "out") -> Path:
    """An ``.mp4`` path in an existing folder, not a folder itself."""
    out = Path(path)
    if out.suffix.lower() != ".mp4":
        raise ParameterError(name, str(path), "a file name ending in .mp4")
    if out.is_dir():
        raise ParameterError(name, str(path), "a file path, not a folder")
    if not out.parent.is_dir():
        raise ParameterError(name, str(path), "a path in an existing folder")
    return out


# --------------------------------------------------------------------------- resampling


@dataclass(frozen=True, eq=False)
class FrameSamples:
    """The trajectory at the video's frame instants ``t = k / fps`` (linear interpolation)."""

    t: np.ndarray  # s
    ref: np.ndarray  # rad
    theta_d: np.ndarray  # rad
    theta_l: np.ndarray  # rad
    tau: np.ndarray  # N m
    backlash_angle: np.ndarray  # rad, load side

    def __len__(self) -> int:
        return int(self.t.size)


def frame_count(t_end: float, fps: Fraction) -> int:
    """Frames at ``k / fps`` for ``k = 0, 1, ...`` up to ``t_end`` (``floor(t_end fps) + 1``)."""
    return int(math.floor(t_end * fps + 1e-9)) + 1


def resample(trajectory: Trajectory, fps) -> FrameSamples:
    """``trajectory`` at ``k / fps`` from 0 to its last sample; before its first sample it holds.

    Raises
    ------
    ParameterError
        ``trajectory``: non-finite values in the columns drawn, or the last
        sample before ``t = 0``.
    """
    rate = check_fps(fps)
    if not isinstance(trajectory, Trajectory):
        raise ParameterError("trajectory", type(trajectory).__name__, "a twin.trajectory.Trajectory")
    columns = ("t", "ref", "theta_d", "theta_l", "tau", "backlash_angle")
    for name in columns:
        if not np.all(np.isfinite(getattr(trajectory, name))):
            raise ParameterError(f"trajectory.{name}", "non-finite values", "finite values to draw")
    t_end = float(trajectory.t[-1])
    if t_end < 0:
        raise ParameterError("trajectory.t", t_end, "a trajectory that reaches t >= 0 (video starts at 0)")
    n = frame_count(t_end, rate)
    times = np.arange(n) * (rate.denominator / rate.numerator)
    return FrameSamples(times, *(np.interp(times, trajectory.t, getattr(trajectory, c))
                                 for c in columns[1:]))


# --------------------------------------------------------------------------- overlay


_PANEL_RGBA = (12, 16, 24, 170)
_TEXT = (240, 240, 240, 255)
_LOAD = (255, 196, 40)
_REF = (190, 190, 190)
_TORQUE = (90, 170, 255)
_SATURATED = (235, 70, 60)


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)  # FreeType (Pillow >= 10.1)
    except (TypeError, OSError, ImportError):  # a Pillow without FreeType: the bitmap font
        return ImageFont.load_default()


def _blend(region: np.ndarray, rgba: np.ndarray) -> None:
    """Alpha-composite ``rgba`` (h, w, 4 uint8) over ``region`` (h, w, 3 uint8) in place."""
    a = rgba[..., 3:4].astype(np.uint16)
    mixed = (region.astype(np.uint16) * (255 - a) + rgba[..., :3].astype(np.uint16) * a + 127) // 255
    region[...] = mixed.astype(np.uint8)


class Overlay:
    """Time, load angle against reference, torque, and a strip chart, drawn onto frames.

    Layout (scaled with the frame height; below 240 px the title is left out
    and the text is set small): a translucent panel at the top left with the
    title, ``t``, load angle and reference, torque and a torque bar over
    ``+-torque_limit`` (red at the limit); a strip chart along the bottom with
    load angle and reference over the whole video span and a cursor at the
    current frame.

    Parameters
    ----------
    samples
        The trajectory at the frame instants (:func:`resample`).
    trajectory
        The whole trajectory, for the strip chart's traces.
    width, height
        Frame size (px).
    torque_limit
        Torque at the ends of the torque bar (N m), ``plant.torque_limit``.
    title
        A first line (e.g. ``"hinf / twin / nominal"``), or ``None``.
    """

    def __init__(self, samples: FrameSamples, trajectory: Trajectory, *, width: int, height: int,
                 torque_limit: float, title: str | None = None):
        from PIL import Image, ImageDraw

        self._samples = samples
        self._limit = float(torque_limit)
        compact = height < 240
        self._title = None if compact else title
        s = height / 480.0
        self._font = _font(max(7, round((13 if compact else 15) * s)))
        self._pad = max(2, round(6 * s))
        margin = max(2, round(8 * s))
        probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
        self._line = probe.textbbox((0, 0), "Ag", font=self._font)[3] + max(1, round(3 * s))
        widest = self._text(0, sample=False)
        text_w = max(probe.textlength(line, font=self._font) for line in widest)
        self._bar_h = max(3, round(7 * s))
        self._panel_w = min(width - 2 * margin, int(math.ceil(text_w)) + 2 * self._pad)
        self._panel_h = min(height // 2, len(widest) * self._line + self._bar_h + 3 * self._pad)
        self._panel_xy = (margin, margin)

        # Strip chart: a label band, then load angle and reference over the video span.
        small = _font(max(7, round(12 * s)))
        label_h = probe.textbbox((0, 0), "Ag", font=small)[3] + 2
        chart_h = max(label_h + 10, round(0.2 * height))
        x0, y0 = margin, height - margin - chart_h
        cw = width - 2 * margin
        self._chart = (x0, y0, cw, chart_h)
        t_span = max(float(samples.t[-1]), 1e-9)
        grid = np.linspace(0.0, t_span, max(2, 2 * cw))
        load = np.interp(grid, trajectory.t, trajectory.theta_l)
        ref = np.interp(grid, trajectory.t, trajectory.ref)
        lo, hi = float(min(load.min(), ref.min())), float(max(load.max(), ref.max()))
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        top, bottom = label_h + 1, chart_h - 3  # rows of the plot area

        def ys(v):
            return top + (hi - np.asarray(v)) / (hi - lo) * (bottom - top)

        xs = grid / t_span * (cw - 1)
        chart = Image.new("RGBA", (cw, chart_h), _PANEL_RGBA)
        draw = ImageDraw.Draw(chart)
        line_w = max(1, round(2 * s))
        draw.line(list(zip(xs, ys(ref))), fill=_REF + (255,), width=line_w)
        draw.line(list(zip(xs, ys(load))), fill=_LOAD + (255,), width=line_w)
        draw.text((self._pad, 1), "load angle", font=small, fill=_LOAD + (255,))
        draw.text((self._pad + probe.textlength("load angle   ", font=small), 1), "reference",
                  font=small, fill=_REF + (255,))
        self._chart_rgba = np.asarray(chart).copy()
        self._cursor_x = np.clip(np.round(samples.t / t_span * (cw - 1)), 0, cw - 1).astype(int) + x0
        self._load_y = np.clip(np.round(ys(samples.theta_l)), 0, chart_h - 1).astype(int) + y0
        self._dot = max(1, round(3 * s))

    @property
    def chart_box(self) -> tuple[int, int, int, int]:
        """``(x, y, width, height)`` of the strip chart in the frame (px)."""
        return self._chart

    @property
    def panel_box(self) -> tuple[int, int, int, int]:
        """``(x, y, width, height)`` of the text panel in the frame (px)."""
        return (*self._panel_xy, self._panel_w, self._panel_h)

    def cursor_column(self, i: int) -> int:
        """Frame column of the strip chart's cursor at frame ``i``: time ``t_i`` across the chart."""
        return int(self._cursor_x[i])

    def _text(self, i: int, *, sample: bool = True) -> list[str]:
        if sample:
            sm = self._samples
            t, load, ref, tau = sm.t[i], sm.theta_l[i], sm.ref[i], sm.tau[i]
        else:  # the widest numbers, to size the panel once
            t, load, ref, tau = 888.888, -88.8888, -88.8888, -88.888
        lines = [] if self._title is None else [self._title]
        lines += [f"t {t:7.3f} s",
                  f"load {load:+8.4f} rad   ref {ref:+8.4f} rad",
                  f"torque {tau:+7.3f} N m"]
        return lines

    def draw(self, frame: np.ndarray, i: int) -> None:
        """Draw the overlay of frame ``i`` onto ``frame`` (``(height, width, 3)`` uint8) in place."""
        from PIL import Image, ImageDraw

        # Text panel and torque bar.
        pw, ph = self._panel_w, self._panel_h
        panel = Image.new("RGBA", (pw, ph), _PANEL_RGBA)
        draw = ImageDraw.Draw(panel)
        y = self._pad
        for line in self._text(i):
            draw.text((self._pad, y), line, font=self._font, fill=_TEXT)
            y += self._line
        tau = float(self._samples.tau[i])
        x_left, x_right = self._pad, pw - self._pad - 1
        mid = (x_left + x_right) / 2.0
        y_bar = min(ph - self._pad - self._bar_h, y + self._pad // 2)
        draw.rectangle((x_left, y_bar, x_right, y_bar + self._bar_h - 1), outline=_REF + (255,))
        fraction = max(-1.0, min(1.0, tau / self._limit)) if self._limit > 0 else 0.0
        end = mid + fraction * (x_right - x_left - 2) / 2.0
        colour = _SATURATED if abs(tau) >= 0.999 * self._limit else _TORQUE
        if abs(end - mid) >= 0.5:
            draw.rectangle((min(mid, end), y_bar + 1, max(mid, end), y_bar + self._bar_h - 2),
                           fill=colour + (255,))
        draw.line((mid, y_bar, mid, y_bar + self._bar_h - 1), fill=_TEXT)
        x0, y0 = self._panel_xy
        _blend(frame[y0:y0 + ph, x0:x0 + pw], np.asarray(panel))

        # Strip chart with the cursor at this frame.
        cx0, cy0, cw, ch = self._chart
        _blend(frame[cy0:cy0 + ch, cx0:cx0 + cw], self._chart_rgba)
        cx = int(self._cursor_x[i])
        frame[cy0:cy0 + ch, cx] = _TEXT[:3]
        cy, r = int(self._load_y[i]), self._dot
        frame[max(cy0, cy - r):min(cy0 + ch, cy + r + 1),
              max(cx0, cx - r):min(cx0 + cw, cx + r + 1)] = _LOAD


# --------------------------------------------------------------------------- renderer


@dataclass(frozen=True)
class VideoInfo:
    """What :meth:`VideoRenderer.render` wrote."""

    path: Path
    frames: int
    width: int  # px
    height: int  # px
    fps: float  # frames per second
    seconds: float  # playing time, frames / fps
    camera: str


def camera_names(model) -> tuple[str, ...]:
    """Names of the model's cameras, in id order (``scene.xml``: ``overview``, ``top``)."""
    import mujoco

    return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"camera{i}"
                 for i in range(model.ncam))


class _Offscreen:
    """MuJoCo's offscreen rendering in a GL context of the chosen backend.

    The public calls ``mujoco.Renderer`` makes (``MjvScene``, ``MjrContext`` on
    the offscreen buffer, ``mjv_updateScene``, ``mjr_render``,
    ``mjr_readPixels``), with the context made by
    :func:`twin.gl_backend.create_context`: ``mujoco.Renderer`` takes its
    context class from ``MUJOCO_GL`` as it was when ``mujoco`` was first
    imported, which is GLFW (no display, no context) when it was unset.
    """

    def __init__(self, model, *, width: int, height: int, backend: GLBackend, camera_id: int,
                 reflections: bool):
        import mujoco

        self._mujoco = mujoco
        self._context = create_context(backend, width, height)
        try:
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        except Exception as err:  # the context exists but MuJoCo cannot draw in it
            self._context.free()
            raise context_error(backend, err) from None
        self.gl_renderer = backend.gl_renderer or _gl_renderer_name()
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 4 * model.ngeom))
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = reflections
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = camera_id
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, model, data, out: np.ndarray) -> np.ndarray:
        """Draw ``data``'s pose into ``out`` (``(height, width, 3)`` uint8, top row first)."""
        mujoco = self._mujoco
        if self._context is None:
            raise RuntimeError("render after close")
        self._context.make_current()
        mujoco.mjv_updateScene(model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._mjr)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._mjr)
        out[...] = self._rgb[::-1]  # OpenGL's first row is the bottom one
        return out

    def close(self) -> None:
        if self._context is not None:
            self._context.make_current()
            self._mjr.free()
            self._context.free()
            self._context = None


class TwinPoser:
    """Poses a twin's mechanism from recorded angles (no GL): the replay of the module docstring.

    Works on :class:`~twin.physics.TwinPhysics` of ``twin`` (sharing its model).
    """

    def __init__(self, twin: "TwinModel"):
        import mujoco

        from twin.physics import TwinPhysics

        self._mujoco = mujoco
        self.physics = TwinPhysics.from_twin(twin)
        tr = twin.plant.transmission
        self._g_di, self._g_il = tr.g_di, tr.g_il

    def pose(self, *, theta_d: float, theta_l: float, backlash_angle: float = 0.0) -> None:
        """Set the hinges from ``theta_d``, ``theta_l``, ``backlash_angle``; run ``mj_forward``."""
        physics, ids = self.physics, self.physics.ids
        qpos = physics.mj_data.qpos
        qpos[ids.qpos_drive] = theta_d
        qpos[ids.qpos_load] = theta_l
        if ids.qpos_idler >= 0:
            qpos[ids.qpos_idler] = theta_d / self._g_di
        if ids.qpos_slack >= 0:
            qpos[ids.qpos_slack] = -self._g_il * backlash_angle
        physics.pose_visuals()
        self._mujoco.mj_forward(physics.mj_model, physics.mj_data)


class VideoRenderer:
    """One offscreen MuJoCo renderer for one twin model; renders any number of videos.

    Creating the GL context and uploading the scene costs about a second on a
    CPU: make one renderer and call :meth:`render` for each trajectory of the
    same scenario and case (e.g. every controller's nominal run). Close it
    (or use it as a context manager) to free the GL context.

    Parameters
    ----------
    twin
        The compiled twin (:func:`twin.builder.build_scenario_twin`, with the
        scene). The renderer works on a private copy of its model (whose
        offscreen buffer it may enlarge and whose shadow map it makes
        :data:`SHADOW_SIZE`), never on ``twin.model`` itself.
    camera
        A camera of the scene by name; the first one (``overview``) by default.
    size
        ``(width, height)`` in px, even, each in ``32..4096``.
    reflections
        Draw the floor's reflection (slower; module docstring).
    backend
        The OpenGL backend; :func:`twin.gl_backend.ensure_backend` by default.

    Raises
    ------
    ParameterError
        A bad size or camera name (the message lists the cameras), or no
        OpenGL backend (``MUJOCO_GL``, with what to install).
    """

    def __init__(self, twin: "TwinModel", *, camera: str | None = None,
                 size: tuple[int, int] = DEFAULT_SIZE, reflections: bool = False,
                 backend: GLBackend | None = None):
        width, height = check_size(size)
        if not isinstance(reflections, bool):
            raise ParameterError("reflections", reflections, "true or false")
        self._offscreen = None
        model = copy.copy(twin.model)
        cameras = camera_names(model)
        if not cameras:
            raise ParameterError("camera", camera, "a twin built with its scene (scene.xml cameras)")
        name = cameras[0] if camera is None else camera
        if name not in cameras:
            raise ParameterError("camera", camera, "one of the scene's cameras: " + ", ".join(cameras))
        self.backend: GLBackend = ensure_backend() if backend is None else backend
        buffer = model.vis.global_
        buffer.offwidth, buffer.offheight = max(buffer.offwidth, width), max(buffer.offheight, height)
        model.vis.quality.shadowsize = min(model.vis.quality.shadowsize, SHADOW_SIZE)
        self._poser = TwinPoser(dataclasses.replace(twin, model=model))
        self.twin = twin
        self.camera = name
        self.cameras = cameras
        self.width, self.height = width, height
        self._offscreen = _Offscreen(model, width=width, height=height, backend=self.backend,
                                     camera_id=cameras.index(name), reflections=reflections)
        self.gl_renderer = self._offscreen.gl_renderer
        self._buffer = np.empty((height, width, 3), dtype=np.uint8)
        # The first frame a new GL context draws differs slightly from every later one (by a
        # few levels); draw it here, so that the same trajectory always gives the same video.
        self.pose(theta_d=0.0, theta_l=0.0)
        self._draw()

    @classmethod
    def for_scenario(cls, scenario: "Scenario", case: str | None = None, **kwargs) -> "VideoRenderer":
        """A renderer of ``scenario``'s twin at inertia case ``case`` (``None``: the paper's) with its effects."""
        from twin.builder import build_scenario_twin

        return cls(build_scenario_twin(scenario, case), **kwargs)

    # -- lifetime
    def close(self) -> None:
        """Free the GL context (idempotent)."""
        if getattr(self, "_offscreen", None) is not None:
            self._offscreen.close()
            self._offscreen = None

    def __enter__(self) -> "VideoRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # at interpreter exit the GL libraries may be gone; nothing to free then
            pass

    # -- one picture
    def pose(self, *, theta_d: float, theta_l: float, backlash_angle: float = 0.0) -> None:
        """Set the mechanism to a recorded pose (:meth:`TwinPoser.pose`)."""
        self._poser.pose(theta_d=theta_d, theta_l=theta_l, backlash_angle=backlash_angle)

    def _draw(self) -> np.ndarray:
        if self._offscreen is None:
            raise RuntimeError("VideoRenderer used after close()")
        physics = self._poser.physics
        return self._offscreen.render(physics.mj_model, physics.mj_data, self._buffer)

    def frame(self, *, theta_d: float, theta_l: float, backlash_angle: float = 0.0) -> np.ndarray:
        """The picture of one pose, ``(height, width, 3)`` uint8 RGB, top row first (a new array)."""
        self.pose(theta_d=theta_d, theta_l=theta_l, backlash_angle=backlash_angle)
        return self._draw().copy()

    @property
    def physics(self):
        """The :class:`~twin.physics.TwinPhysics` the renderer poses (on its private model)."""
        return self._poser.physics

    # -- a video
    def render(self, trajectory: Trajectory, out_path: str | os.PathLike, *, fps=DEFAULT_FPS,
               overlay: bool = True, title: str | None = None,
               progress: ProgressCallback | None = None) -> VideoInfo:
        """Replay ``trajectory`` into the H.264 MP4 ``out_path``, atomically.

        Parameters
        ----------
        trajectory
            A twin trajectory (run-folder columns).
        out_path
            The ``.mp4`` to write, in an existing folder; replaced if it exists.
        fps
            Frames per second of video (= of simulated time), in ``1..240``.
        overlay
            Draw time, load angle against reference, torque and the strip chart.
        title
            First line of the overlay (e.g. ``"hinf / twin / nominal"``).
        progress
            Called as ``progress(done, total)`` after each frame.

        Returns
        -------
        VideoInfo
        """
        import av

        rate = check_fps(fps)
        out = check_out_path(out_path)
        if not isinstance(overlay, bool):
            raise ParameterError("overlay", overlay, "true or false")
        samples = resample(trajectory, rate)
        drawn = (Overlay(samples, trajectory, width=self.width, height=self.height,
                         torque_limit=self.twin.plant.torque_limit, title=title)
                 if overlay else None)
        n = len(samples)
        tmp = temp_path_beside(out)
        try:
            with av.open(str(tmp), mode="w", format="mp4",
                         options={"movflags": "+faststart"}) as container:
                stream = container.add_stream(VIDEO_CODEC, rate=rate, options=dict(ENCODER_OPTIONS))
                stream.width, stream.height, stream.pix_fmt = self.width, self.height, PIXEL_FORMAT
                stream.codec_context.time_base = Fraction(rate.denominator, rate.numerator)
                for i in range(n):
                    self.pose(theta_d=float(samples.theta_d[i]), theta_l=float(samples.theta_l[i]),
                              backlash_angle=float(samples.backlash_angle[i]))
                    image = self._draw()
                    if drawn is not None:
                        drawn.draw(image, i)
                    frame = av.VideoFrame.from_ndarray(image, format="rgb24")
                    frame.pts = i
                    for packet in stream.encode(frame):
                        container.mux(packet)
                    if progress is not None:
                        progress(i + 1, n)
                for packet in stream.encode(None):
                    container.mux(packet)
            os.replace(tmp, out)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return VideoInfo(out, n, self.width, self.height, float(rate), float(n / rate), self.camera)


def _gl_renderer_name() -> str:
    """``GL_RENDERER`` of the current context (the renderer's, just made current), or ``""``."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
        return name.decode() if name else ""
    except Exception:  # no PyOpenGL, or a platform it cannot query: the name is only informative
        return ""


def render_trajectory_video(*, scenario: "Scenario", case: str, trajectory: Trajectory,
                            out_path: str | os.PathLike, camera: str | None = None,
                            size: tuple[int, int] = DEFAULT_SIZE, fps=DEFAULT_FPS,
                            overlay: bool = True, title: str | None = None,
                            reflections: bool = False,
                            progress: ProgressCallback | None = None) -> VideoInfo:
    """Render one twin trajectory of ``scenario`` at inertia ``case`` into an MP4.

    A :class:`VideoRenderer` made and closed for this one video; for several
    videos of the same scenario and case, make one renderer and call its
    :meth:`~VideoRenderer.render` for each (or :func:`render_run_videos`).
    Parameters as there.
    """
    check_fps(fps)
    check_out_path(out_path)
    with VideoRenderer.for_scenario(scenario, case, camera=camera, size=size,
                                    reflections=reflections) as renderer:
        return renderer.render(trajectory, out_path, fps=fps, overlay=overlay, title=title,
                               progress=progress)


def render_run_videos(*, run, scenario: "Scenario", case: str,
                      trajectories: Mapping[str, Trajectory], camera: str | None = None,
                      size: tuple[int, int] = DEFAULT_SIZE, fps=DEFAULT_FPS, overlay: bool = True,
                      reflections: bool = False,
                      progress: ProgressCallback | None = None) -> Iterator[tuple[str, str]]:
    """Render the twin run of each controller at ``case`` into a run folder being written.

    Parameters
    ----------
    run
        The :class:`~twin.runfolder.RunFolderWriter` of :func:`twin.runfolder.atomic_run_folder`.
    scenario, case
        The run's scenario and the inertia case of the trajectories.
    trajectories
        ``{controller: twin trajectory}`` at ``case``.
    camera, size, fps, overlay, reflections, progress
        As for :meth:`VideoRenderer.render`; one renderer serves every video.

    Yields
    ------
    tuple[str, str]
        ``(controller, relpath)`` after each video is written, ``relpath`` the
        video's path in the run folder (:func:`video_relpath`), where
        :mod:`twin.review` finds it.
    """
    check_fps(fps)
    relpaths = {name: video_relpath(controller=name, case=case) for name in trajectories}
    with VideoRenderer.for_scenario(scenario, case, camera=camera, size=size,
                                    reflections=reflections) as renderer:
        for name, trajectory in trajectories.items():
            renderer.render(trajectory, run.path_for(relpaths[name]), fps=fps, overlay=overlay,
                            title=f"{name} / twin / {case}", progress=progress)
            yield name, relpaths[name]


# --------------------------------------------------------------------------- progress


class StderrProgress:
    """A one-line progress display: ``label: 120/301 frames (40 %)``, redrawn at most 10 times a second."""

    def __init__(self, label: str, *, stream: TextIO | None = None, interval: float = 0.1):
        self._label = label
        self._stream = sys.stderr if stream is None else stream
        self._interval = interval
        self._last = -math.inf

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - self._last < self._interval:
            return
        self._last = now
        end = "\n" if done >= total else ""
        self._stream.write(f"\r{self._label}: {done}/{total} frames ({100 * done // max(total, 1)} %)"
                           + end)
        self._stream.flush()


# --------------------------------------------------------------------------- benchmark


@dataclass(frozen=True)
class RenderSpeed:
    """Measured rendering speed (:func:`measure_render_fps`)."""

    frames: int
    width: int
    height: int
    overlay: bool
    reflections: bool
    backend: str  # MUJOCO_GL
    gl_renderer: str  # e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    render_fps: float  # pose + mj_forward + draw + read back, frames per second
    fps: float  # the whole video: render, overlay, H.264 encode, MP4 write


def benchmark_trajectory(*, seconds: float, reference: float, backlash: float,
                         torque_limit: float, g_dl: float) -> Trajectory:
    """A smooth synthetic twin trajectory for timing: the load moving to ``reference`` with a
    decaying oscillation, the drive geared to it, the gap swept, the torque within its limit."""
    t = np.arange(0.0, seconds + 5e-4, 1e-3)
    s = np.clip(t / max(seconds, 1e-9), 0.0, 1.0)
    theta_l = reference * (0.5 - 0.5 * np.cos(np.pi * s)) + 0.05 * np.sin(12.0 * t) * np.exp(-t)
    gap = backlash * np.sin(7.0 * t)
    zeros = np.zeros_like(t)
    return Trajectory(t=t, ref=np.full_like(t, reference), theta_d=g_dl * (theta_l + gap),
                      theta_l=theta_l, omega_d=zeros, omega_l=zeros,
                      tau=torque_limit * np.sin(3.0 * t), backlash_angle=gap,
                      friction_d=zeros, friction_l=zeros)


def measure_render_fps(*, frames: int = 60, size: tuple[int, int] = DEFAULT_SIZE,
                       overlay: bool = True, fps=DEFAULT_FPS, camera: str | None = None,
                       reflections: bool = False, scenario: "Scenario | None" = None) -> RenderSpeed:
    """Frames per second of rendering a twin video (the default scenario's nominal twin).

    One warm-up frame (shader compilation) is not counted. ``render_fps``
    times :meth:`VideoRenderer.frame` alone over ``frames`` poses;
    ``fps`` times a whole :meth:`VideoRenderer.render` of ``frames`` frames
    (overlay, encoding and the MP4 in a temporary folder included).
    """
    from twin.scenario import Scenario

    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 2:
        raise ParameterError("frames", frames, "an integer >= 2")
    rate = check_fps(fps)
    scenario = Scenario() if scenario is None else scenario
    plant = scenario.plant
    traj = benchmark_trajectory(seconds=float((frames - 1) / rate), reference=scenario.reference,
                                backlash=plant.backlash, torque_limit=plant.torque_limit,
                                g_dl=plant.transmission.g_dl)
    samples = resample(traj, rate)
    with VideoRenderer.for_scenario(scenario, scenario.box.paper_case().name, camera=camera, size=size,
                                    reflections=reflections) as renderer:
        renderer.frame(theta_d=0.0, theta_l=0.0)
        start = time.perf_counter()
        for i in range(len(samples)):
            renderer.frame(theta_d=float(samples.theta_d[i]), theta_l=float(samples.theta_l[i]),
                           backlash_angle=float(samples.backlash_angle[i]))
        render_s = time.perf_counter() - start
        with tempfile.TemporaryDirectory(prefix="belt-twin-render-bench-") as folder:
            start = time.perf_counter()
            info = renderer.render(traj, Path(folder) / "bench.mp4", fps=rate, overlay=overlay)
            total_s = time.perf_counter() - start
        return RenderSpeed(info.frames, renderer.width, renderer.height, overlay, reflections,
                           renderer.backend.name, renderer.gl_renderer,
                           len(samples) / render_s, info.frames / total_s)
