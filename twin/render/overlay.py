"""The optional overlay of a video frame, drawn with Pillow and numpy onto each frame.

It shows the time, the load angle against the reference, the motor torque with
a bar over ``+-torque_limit``, and a strip chart of load angle and reference
over the whole run with a cursor at the current frame.
"""

from __future__ import annotations

import math

import numpy as np

from twin.render.frames import FrameSamples
from twin.runs.trajectory import Trajectory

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
