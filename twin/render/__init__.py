"""Headless MP4 video of a twin run: the OpenGL backend, the offscreen renderer and its cameras,
the frames, the overlay, the H.264 encoding, the measured speed.

May use ``runs`` (trajectory, run folder), ``plant``, MuJoCo, PyAV and Pillow, each imported
only when a video is made. The public names are re-exported: ``from twin.render import VideoRenderer``.
"""

from twin.render.settings import (DEFAULT_SIZE, DEFAULT_FPS, MIN_SIDE, MAX_SIDE, MAX_FPS, video_relpath,
                                  parse_size, check_size, check_fps, check_out_path)
from twin.render.frames import FrameSamples, frame_count, resample
from twin.render.overlay import Overlay
from twin.render.offscreen import SHADOW_SIZE, camera_names, TwinPoser
from twin.render.video import (VIDEO_CODEC, PIXEL_FORMAT, ENCODER_OPTIONS, VideoInfo, VideoRenderer,
                               render_trajectory_video, render_run_videos)
from twin.render.progress import ProgressCallback, StderrProgress
from twin.render.speed import RenderSpeed, benchmark_trajectory, measure_render_fps

__all__ = [
    "DEFAULT_SIZE", "DEFAULT_FPS", "MIN_SIDE", "MAX_SIDE", "MAX_FPS", "video_relpath", "parse_size",
    "check_size", "check_fps", "check_out_path", "FrameSamples", "frame_count", "resample", "Overlay",
    "SHADOW_SIZE", "camera_names", "TwinPoser", "VIDEO_CODEC", "PIXEL_FORMAT", "ENCODER_OPTIONS", "VideoInfo",
    "VideoRenderer", "render_trajectory_video", "render_run_videos", "ProgressCallback", "StderrProgress",
    "RenderSpeed", "benchmark_trajectory", "measure_render_fps",
]
