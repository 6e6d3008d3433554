"""The paper's figures show what they claim: both plants, the gap, the torque limit, the zoom, the cases."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from twin.paper.figures import PAPER_FIGURES, ZOOM_SECONDS, cases_load_angle, paper_figure
from twin.presentation.png import png_bytes
from twin.runs.trajectory import Trajectory

LIMIT = 0.5


def _run(scale: float, wiggle: float) -> Trajectory:
    """A synthetic step response with a chattering torque (1 kHz, 2 s)."""
    t = np.arange(0.0, 2.0005, 1e-3)
    theta_l = math.pi / 2 * scale * (1 - np.exp(-t / 0.2)) + wiggle * np.sin(40 * t)
    chatter = 0.02 * np.sign(np.sin(2 * math.pi * 250 * t))
    zeros = np.zeros_like(t)
    return Trajectory(t=t, ref=zeros + math.pi / 2, theta_d=4 * theta_l, theta_l=theta_l, omega_d=zeros,
                      omega_l=zeros, tau=0.3 * np.exp(-t / 0.1) + chatter, backlash_angle=zeros,
                      friction_d=zeros, friction_l=zeros)


RUNS = {("hinf", "twin"): _run(1.0, 1e-3), ("hinf", "reduced"): _run(1.0, 0.0),
        ("robust_lq", "twin"): _run(0.99, 2e-3), ("robust_lq", "reduced"): _run(0.99, 0.0)}


def _figure(number):
    spec = next(f for f in PAPER_FIGURES if f.number == number)
    fig = paper_figure(spec, RUNS, case="vertex1 (the paper's case)", reference=math.pi / 2, backlash=0.021,
                       torque_limit=LIMIT)
    fig.canvas.draw()
    return fig


def _legend_clear_of_axes(fig):
    legend = fig.legends[0].get_window_extent()
    for ax in fig.axes:
        box = ax.get_window_extent()
        assert legend.x0 >= box.x1 or legend.y1 <= box.y0 or legend.y0 >= box.y1, "legend over an axes"


def test_figure5_draws_both_plants_and_their_difference():
    fig = _figure(5)
    main, gap = fig.axes
    labels = [line.get_label() for line in main.lines]
    assert {"hinf (twin)", "hinf (reduced)", "robust_lq (twin)", "robust_lq (reduced)"} <= set(labels)
    twin = next(line for line in main.lines if line.get_label() == "hinf (twin)")
    reduced = next(line for line in main.lines if line.get_label() == "hinf (reduced)")
    assert reduced.get_linewidth() > twin.get_linewidth() and reduced.get_zorder() < twin.get_zorder()
    expected = RUNS[("hinf", "twin")].theta_l - RUNS[("hinf", "reduced")].theta_l
    assert any(np.array_equal(line.get_ydata(), expected) for line in gap.lines)
    _legend_clear_of_axes(fig)
    assert png_bytes(fig).startswith(b"\x89PNG")


def test_figure6_marks_the_torque_limit_and_zooms_on_the_start():
    fig = _figure(6)
    full, zoom = fig.axes
    levels = sorted(line.get_ydata()[0] for line in full.lines if len(set(line.get_ydata())) == 1)
    assert levels == [-LIMIT, LIMIT]
    assert full.get_ylim()[0] <= -LIMIT and full.get_ylim()[1] >= LIMIT
    assert zoom.get_xlim() == pytest.approx((0.0, ZOOM_SECONDS))
    raw = [line for line in zoom.lines if line.get_label() != "_nolegend_"]
    assert any(np.ptp(np.diff(line.get_ydata())) > 0.03 for line in raw)  # the chatter is still drawn
    _legend_clear_of_axes(fig)
    plt.close(fig)


def test_the_cases_figure_shows_each_case_minus_the_papers():
    runs = {(c, p, case): _run(scale, 0.0) for c in ("hinf",) for p in ("twin", "reduced")
            for case, scale in (("vertex1", 1.0), ("vertex2", 0.98), ("vertex3", 1.01))}
    fig = cases_load_angle(runs, cases=("vertex1", "vertex2", "vertex3"), reference=math.pi / 2)
    first, second, third = fig.axes
    base = runs[("hinf", "twin", "vertex1")].theta_l
    assert any(np.array_equal(line.get_ydata(), base) for line in first.lines)
    for ax, case in ((second, "vertex2"), (third, "vertex3")):
        difference = runs[("hinf", "twin", case)].theta_l - base
        assert any(np.array_equal(line.get_ydata(), difference) for line in ax.lines)
        assert "minus vertex1" in ax.get_ylabel()
    plt.close(fig)
