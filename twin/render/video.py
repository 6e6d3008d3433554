"""Headless video of a twin run: replay a trajectory in MuJoCo's offscreen renderer, encode H.264 MP4.

The twin's recorded trajectory (``trajectories/<controller>__twin__<case>.csv``)
is replayed kinematically: at each video frame (:mod:`twin.render.frames`) the
hinges are set from the recorded columns (:class:`~twin.render.offscreen.TwinPoser`),
``mj_forward`` poses the bodies, and MuJoCo's offscreen renderer draws the scene
from one of ``assets/scene.xml``'s cameras. Nothing is re-simulated, so the
video shows exactly the run the metrics were computed on.

Encoding: PyAV (which ships FFmpeg and libx264; no system ffmpeg), H.264
High profile, ``yuv420p``, no B-frames (presentation order = decode order,
first frame at 0), constant quality CRF 20, ``+faststart``. The MP4 is
written to a hidden temporary file beside the output and renamed when
complete: a failed or interrupted render leaves nothing behind.

``mujoco``, PyAV and Pillow are imported only when a video is made:
importing this module is cheap.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, Mapping

import numpy as np

from twin.errors import ParameterError
from twin.render.frames import resample
from twin.render.gl_backend import GLBackend, ensure_backend
from twin.render.offscreen import OffscreenContext, SHADOW_SIZE, TwinPoser, camera_names
from twin.render.overlay import Overlay
from twin.render.progress import ProgressCallback
from twin.render.settings import (DEFAULT_FPS, DEFAULT_SIZE, VIDEO_COMMENT, check_fps, check_out_path, check_size,
                                  video_relpath)
from twin.runs.trajectory import Trajectory
from twin.scenario.tomlio import temp_path_beside

if TYPE_CHECKING:  # pragma: no cover
    from twin.plant.builder import TwinModel
    from twin.scenario import Scenario

VIDEO_CODEC = "libx264"
PIXEL_FORMAT = "yuv420p"
ENCODER_OPTIONS = {"crf": "20", "preset": "fast", "bf": "0", "profile": "high"}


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


class VideoRenderer:
    """One offscreen MuJoCo renderer for one twin model; renders any number of videos.

    Creating the GL context and uploading the scene costs about a second on a
    CPU: make one renderer and call :meth:`render` for each trajectory of the
    same scenario and case (e.g. every controller's nominal run). Close it
    (or use it as a context manager) to free the GL context.

    Parameters
    ----------
    twin
        The compiled twin (:func:`twin.plant.builder.build_scenario_twin`, with the
        scene). The renderer works on a private copy of its model (whose
        offscreen buffer it may enlarge and whose shadow map it makes
        :data:`SHADOW_SIZE`), never on ``twin.model`` itself.
    camera
        A camera of the scene by name; the first one (``overview``) by default.
    size
        ``(width, height)`` in px, even, each in ``32..4096``.
    reflections
        Draw the floor's reflection (slower; :mod:`twin.render.offscreen`).
    backend
        The OpenGL backend; :func:`twin.render.gl_backend.ensure_backend` by default.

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
        self._offscreen = OffscreenContext(model, width=width, height=height, backend=self.backend,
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
        from twin.plant.builder import build_scenario_twin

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
        """The :class:`~twin.plant.physics.TwinPhysics` the renderer poses (on its private model)."""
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
                container.metadata["comment"] = VIDEO_COMMENT  # ours: render may replace it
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
        The :class:`~twin.runs.folder.RunFolderWriter` of :func:`twin.runs.folder.atomic_run_folder`.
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
