"""The settings of a video and where it goes: size, frame rate, output path, each
checked with a one-line :class:`~twin.errors.ParameterError`; the run folder's video path.
"""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np

from twin.errors import ParameterError

DEFAULT_SIZE = (640, 480)  # width, height (px)
DEFAULT_FPS = 30.0
MIN_SIDE, MAX_SIDE = 32, 4096  # px per side; even numbers only (yuv420p halves both)
MAX_FPS = 240.0
#: The MP4 ``comment`` tag every video of ``belt-twin render`` carries: a file with it may be replaced.
VIDEO_COMMENT = "written by belt-twin render"


def video_relpath(*, controller: str, case: str) -> str:
    """Where a twin run's video goes in its run folder: ``video/<controller>__twin__<case>.mp4``.

    The name :mod:`twin.review` files under ``/camera/<case>/<controller>``.
    """
    from twin.runs.folder import VIDEO_DIR, RunKey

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


def rendered_by_belt_twin(path: Path) -> bool:
    """Whether ``path`` is an MP4 that ``belt-twin render`` wrote (its ``comment`` tag, :data:`VIDEO_COMMENT`)."""
    import av  # PyAV: only when a video is made or checked

    try:
        with av.open(str(path)) as container:
            return container.metadata.get("comment") == VIDEO_COMMENT
    except (OSError, av.FFmpegError, UnicodeDecodeError):
        return False


def check_replaceable(path: Path, *, force: bool, name: str = "--out") -> None:
    """Refuse to overwrite an existing file that belt-twin did not render, unless ``force``.

    Raises
    ------
    ParameterError
        ``name``: the file exists and is not a video of ``belt-twin render``.
    """
    if force or not (path.exists() or path.is_symlink()):
        return
    if path.is_symlink() or not path.is_file() or not rendered_by_belt_twin(path):
        raise ParameterError(name, str(path), "a new file or a video belt-twin rendered (this file exists and "
                                              "was not written by belt-twin: --force replaces it)")
