"""The paper's Figures 5-8 from a run's trajectories (matplotlib, headless).

Figure 5 load-disc angle, 6 input torque, 7 backlash angle, 8 friction: every
controller on both plants, one colour per controller, solid for the twin and
dashed for the reduced model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import matplotlib

from twin.presentation.palette import controller_colour  # noqa: F401 (re-exported)
from twin.presentation.png import png_bytes
from twin.runs.mismatch import load_angle_difference

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PLANT_LINESTYLES = {"twin": "-", "reduced": "--"}


@dataclass(frozen=True)
class PaperFigure:
    """One of the paper's figures: file name, title, y label and the columns it plots."""

    number: int
    filename: str
    title: str
    ylabel: str
    columns: tuple[str, ...]


PAPER_FIGURES = (
    PaperFigure(5, "fig5_load_angle.png", "Figure 5: load disc angle", "theta_l (rad)", ("theta_l",)),
    PaperFigure(6, "fig6_input.png", "Figure 6: input torque", "tau (N m)", ("tau",)),
    PaperFigure(7, "fig7_backlash_angle.png", "Figure 7: backlash angle (load side)",
                "backlash angle (rad)", ("backlash_angle",)),
    PaperFigure(8, "fig8_friction.png", "Figure 8: LuGre friction torque",
                "friction (N m)", ("friction_d", "friction_l")),
)

ZOOM_SECONDS = 0.3  # Figure 6's zoomed panel: the start of the step, where the torque peaks
TORQUE_MEAN_SECONDS = 0.02  # Figure 6's moving mean: the torque's shape under the quantization chatter


def _style(controller: str, plant_kind: str, controllers: list[str]) -> dict:
    """Twin: a thin solid line on top; reduced model: a wide pale band beneath it (both stay visible)."""
    colour = controller_colour(controller, controllers.index(controller))
    if plant_kind == "twin":
        return dict(color=colour, linestyle="-", linewidth=1.0, zorder=3)
    return dict(color=colour, linestyle=PLANT_LINESTYLES.get(plant_kind, ":"), linewidth=2.4, alpha=0.45, zorder=2)


def _moving_mean(t, x, seconds: float):
    """``x`` averaged over a centred window of ``seconds`` (edges: the window shrinks)."""
    import numpy as np

    n = max(1, int(round(seconds / float(np.median(np.diff(t))))))
    kernel = np.ones(n)
    return np.convolve(x, kernel, "same") / np.convolve(np.ones_like(x), kernel, "same")


def paper_figure_png(fig_spec: PaperFigure, trajectories: Mapping[tuple[str, str], object], **kwargs) -> bytes:
    """PNG bytes of :func:`paper_figure`."""
    return png_bytes(paper_figure(fig_spec, trajectories, **kwargs))


def paper_figure(fig_spec: PaperFigure, trajectories: Mapping[tuple[str, str], object], *,
                 case: str, reference: float | None = None, backlash: float | None = None,
                 torque_limit: float | None = None):
    """One paper figure for ``case`` (a label, e.g. ``vertex1 (the paper's case)``), a matplotlib figure.

    ``trajectories`` maps ``(controller, plant_kind)`` to an object with the
    run-folder columns as array attributes (``t``, ``theta_l``, ...). The twin
    is a thin solid line over the reduced model's wide pale band; the legend
    sits outside the axes. Figure 5 adds a panel of twin minus reduced model;
    Figure 6 marks the torque limit, draws the raw (quantized) torque faintly
    under its moving mean and adds a zoomed panel of the first
    :data:`ZOOM_SECONDS`; Figure 7 marks the backlash half-width ``backlash`` (the paper's ``alpha``).
    """
    controllers = sorted({c for c, _ in trajectories})
    runs = sorted(trajectories.items())
    panels = list(fig_spec.columns)
    if fig_spec.number == 5:
        panels.append("mismatch")
    if fig_spec.number == 6:
        panels.append("zoom")
    heights = [1.0 if p not in ("mismatch", "zoom") else 0.7 for p in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9.5, 2.6 + 2.4 * sum(heights)), squeeze=False,
                             gridspec_kw={"height_ratios": heights}, layout="constrained")
    axes = axes[:, 0]
    for ax, panel in zip(axes, panels):
        if panel == "mismatch":
            for controller in controllers:
                twin, reduced = trajectories.get((controller, "twin")), trajectories.get((controller, "reduced"))
                if twin is not None and reduced is not None and len(twin.t) == len(reduced.t):
                    ax.plot(twin.t, load_angle_difference(twin, reduced), linewidth=1.0,
                            color=controller_colour(controller, controllers.index(controller)))
            ax.axhline(0.0, color="k", linewidth=0.6)
            ax.set_ylabel("twin - reduced (rad)")
            ax.set_title("load angle, twin minus reduced model", fontsize=9)
            ax.sharex(axes[0])
        elif panel == "zoom":
            for (controller, plant_kind), traj in runs:
                keep = traj.t <= traj.t[0] + ZOOM_SECONDS
                ax.plot(traj.t[keep], traj.tau[keep], **_style(controller, plant_kind, controllers))
            ax.set_xlim(0.0, ZOOM_SECONDS)
            ax.set_ylabel(fig_spec.ylabel)
            ax.set_title(f"first {ZOOM_SECONDS:g} s, every sample", fontsize=9)
        else:
            for (controller, plant_kind), traj in runs:
                y = getattr(traj, panel)
                style = _style(controller, plant_kind, controllers)
                if panel == "tau":
                    ax.plot(traj.t, y, **{**style, "linewidth": 0.5, "alpha": 0.25, "label": None})
                    y = _moving_mean(traj.t, y, TORQUE_MEAN_SECONDS)
                ax.plot(traj.t, y, **style, label=f"{controller} ({plant_kind})")
            if panel == "theta_l" and reference is not None:
                ax.axhline(reference, color="k", linewidth=0.8, linestyle=":", label="reference")
            if panel == "backlash_angle" and backlash is not None:
                for sign in (-1, 1):
                    ax.axhline(sign * backlash, color="0.4", linewidth=0.8, linestyle=":",
                               label=f"backlash +-alpha = {backlash:g} rad" if sign > 0 else None)
            if panel == "tau":
                ax.set_title(f"thin: every sample (quantization chatter); bold: {TORQUE_MEAN_SECONDS * 1e3:g} ms "
                             "moving mean", fontsize=9)
            ax.set_ylabel({"friction_d": "drive friction F_d (N m)",
                           "friction_l": "load friction F_l (N m)"}.get(panel, fig_spec.ylabel))
            if ax is not axes[0]:
                ax.sharex(axes[0])
        if panel == "tau" and torque_limit is not None:
            for sign in (-1, 1):
                ax.axhline(sign * torque_limit, color="k", linewidth=1.0, linestyle="--",
                           label=f"torque limit +-{torque_limit:g} N m" if sign > 0 else None)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{fig_spec.title}, case {case}", x=0.01, ha="left")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8,
               title="solid: twin; pale band: reduced", title_fontsize=8)
    return fig


def _case_panels(cases: tuple[str, ...], *, title: str, ylabel: str, draw,
                 labels: Mapping[str, str] | None = None, legend_title: str | None = None):
    """One panel per case, stacked on a shared time axis; ``draw(ax, case)`` fills each; legend outside."""
    labels = labels or {}
    fig, axes = plt.subplots(len(cases), 1, figsize=(9.5, 1.0 + 2.3 * len(cases)), sharex=True, squeeze=False,
                             layout="constrained")
    for ax, case in zip(axes[:, 0], cases):
        draw(ax, case)
        ax.set_ylabel(f"{labels.get(case, case)}\n{ylabel}".strip(), fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, x=0.01, ha="left")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside right upper", fontsize=8, title=legend_title, title_fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    return fig


def cases_load_angle_png(trajectories: Mapping[tuple[str, str, str], object], **kwargs) -> bytes:
    """PNG bytes of :func:`cases_load_angle`."""
    return png_bytes(cases_load_angle(trajectories, **kwargs))


def cases_load_angle(trajectories: Mapping[tuple[str, str, str], object], *, cases: tuple[str, ...],
                     reference: float, labels: Mapping[str, str] | None = None):
    """What the inertia case changes: the load angle at ``cases[0]``, then each other case minus it.

    ``trajectories`` maps ``(controller, plant_kind, case)`` to a trajectory. The
    first panel is the load angle at the first case (the paper's); each
    further panel is ``theta_l(case) - theta_l(cases[0])`` for the same
    controller and plant, so that the effect of the inertias is not lost
    in five near-identical step responses. ``labels`` names each panel.
    """
    controllers = sorted({c for c, _, _ in trajectories})
    base = cases[0]

    def draw(ax, case):
        for (controller, plant_kind, c), traj in sorted(trajectories.items()):
            if c != case:
                continue
            style = _style(controller, plant_kind, controllers)
            if case == base:
                ax.plot(traj.t, traj.theta_l, **style, label=f"{controller} ({plant_kind})")
            else:
                first = trajectories.get((controller, plant_kind, base))
                if first is not None and len(first.t) == len(traj.t):
                    ax.plot(traj.t, traj.theta_l - first.theta_l, **style)
        if case == base:
            ax.axhline(reference, color="k", linewidth=0.8, linestyle=":", label="reference")
        else:
            ax.axhline(0.0, color="k", linewidth=0.6)

    names = {c: (labels or {}).get(c, c) for c in cases}
    names.update({c: f"{names[c]}\ntheta_l (rad)" if c == base else f"{names[c]}\nminus {base} (rad)"
                  for c in cases})
    return _case_panels(cases, title=f"Load disc angle at {base}; below, each other case minus {base}",
                            ylabel="", draw=draw, labels=names, legend_title="solid: twin; pale band: reduced")


def mismatch_png(trajectories: Mapping[tuple[str, str, str], object], *, cases: tuple[str, ...]) -> bytes:
    """Twin minus reduced load angle, per controller (colour) and case (panel)."""
    controllers = sorted({c for c, _, _ in trajectories})

    def draw(ax, case):
        for i, controller in enumerate(controllers):
            twin = trajectories.get((controller, "twin", case))
            reduced = trajectories.get((controller, "reduced", case))
            if twin is not None and reduced is not None:
                ax.plot(twin.t, load_angle_difference(twin, reduced), color=controller_colour(controller, i),
                        linewidth=1.1, label=controller)

    return png_bytes(_case_panels(cases, title="Model mismatch: theta_l(twin) - theta_l(reduced)",
                                  ylabel="mismatch (rad)", draw=draw))
