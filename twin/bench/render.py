"""Rendering bench: :func:`twin.render.measure_render_fps` in the bench's report."""

from __future__ import annotations

from dataclasses import dataclass

from twin.scenario import Scenario


@dataclass(frozen=True)
class RenderBench:
    """:func:`twin.render.measure_render_fps` (frames per second)."""

    frames: int
    width: int
    height: int
    backend: str
    gl_renderer: str
    render_fps: float  # pose, mj_forward, draw, read back
    video_fps: float  # the whole video: render, overlay, H.264 encoding, MP4


def bench_render(scenario: Scenario, *, frames: int, size: tuple[int, int]) -> RenderBench:
    """Rendering speed of the scenario's nominal twin (needs a GL backend: ``MUJOCO_GL=egl`` headless)."""
    from twin.render import measure_render_fps

    speed = measure_render_fps(frames=frames, size=size, scenario=scenario)
    return RenderBench(frames=speed.frames, width=speed.width, height=speed.height, backend=speed.backend,
                       gl_renderer=speed.gl_renderer, render_fps=speed.render_fps, video_fps=speed.fps)
