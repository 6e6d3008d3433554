"""Measured rendering speed (``belt-twin bench``): frames per second of drawing and of a whole video."""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from twin.errors import ParameterError
from twin.render.frames import resample
from twin.render.settings import DEFAULT_FPS, DEFAULT_SIZE, check_fps
from twin.render.video import VideoRenderer
from twin.runs.trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from twin.scenario import Scenario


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
    decaying oscillation, the drive geared to it, the backlash swept, the torque within its limit."""
    t = np.arange(0.0, seconds + 5e-4, 1e-3)
    s = np.clip(t / max(seconds, 1e-9), 0.0, 1.0)
    theta_l = reference * (0.5 - 0.5 * np.cos(np.pi * s)) + 0.05 * np.sin(12.0 * t) * np.exp(-t)
    swept = backlash * np.sin(7.0 * t)
    zeros = np.zeros_like(t)
    return Trajectory(t=t, ref=np.full_like(t, reference), theta_d=g_dl * (theta_l + swept),
                      theta_l=theta_l, omega_d=zeros, omega_l=zeros,
                      tau=torque_limit * np.sin(3.0 * t), backlash_angle=swept,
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
