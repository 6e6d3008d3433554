"""The validation's figures (matplotlib, headless), from the ``validation.json`` document.

- :func:`budget_png`: the mismatch budget at a glance: per effect, one bar per
  controller for the RMS and the maximum load-angle mismatch (averaged over the
  cases), on a log scale, with each entry's residual (its effect off) marked;
- :func:`mismatch_png`: the Monte Carlo distributions of the max and the RMS
  mismatch per controller, with the threshold, the exceedance probability's
  interval and the quantiles (:mod:`twin.validation.mismatch_statistics`);
- :func:`samples_png`: every sample in the inertia plane per controller,
  coloured by the twin's settling time (one scale per controller), failed
  samples marked.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import matplotlib
import numpy as np
from matplotlib.transforms import blended_transform_factory

from twin.presentation.palette import controller_colour
from twin.presentation.png import png_bytes

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BUDGET_FIGURE = "budget.png"
MISMATCH_FIGURE = "mc_mismatch.png"
SAMPLES_FIGURE = "mc_samples.png"


def _mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def budget_png(budget: Mapping, controllers: Sequence[str]) -> bytes:
    """Horizontal bars: entries x controllers, RMS (left) and max (right) mismatch, log scale."""
    entries = budget["entries"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.5 * len(entries) + 0.25 * len(entries) * len(controllers) / 3 + 1.5),
                             sharey=True, squeeze=False)
    height = 0.8 / max(1, len(controllers))
    y = np.arange(len(entries))
    for ax, metric, title in ((axes[0, 0], "rms_rad", "RMS mismatch (rad)"), (axes[0, 1], "max_rad", "max mismatch (rad)")):
        for j, name in enumerate(controllers):
            on = [_mean([c["on"][metric] if c["on"] else None for c in e["results"][name].values()])
                  for e in entries]
            off = [_mean([c["residual"][metric] if c["residual"] else None for c in e["results"][name].values()])
                   for e in entries]
            pos = y - 0.4 + height * (j + 0.5)
            colour = controller_colour(name, j)
            ax.barh([p for p, v in zip(pos, on) if v], [v for v in on if v], height=height * 0.9,
                    color=colour, label=name)
            ax.plot([v for v in off if v], [p for p, v in zip(pos, off) if v], "|", color="k", markersize=9)
            left = blended_transform_factory(ax.transAxes, ax.transData)
            for p, v in zip(pos, on):
                if not v:
                    ax.text(0.01, p, "n/a", va="center", fontsize=7, color=colour, transform=left)
        ax.set_xscale("log")
        ax.set_xlabel(title + ", mean over the cases")
        ax.grid(True, axis="x", alpha=0.3)
    axes[0, 0].set_yticks(y, [e["name"] for e in entries], fontsize=8)
    axes[0, 0].invert_yaxis()
    axes[0, 0].legend(fontsize=7, loc="lower right")
    axes[0, 0].set_title("Mismatch budget: twin with the effect on vs the reduced model (|: effect off)",
                         fontsize=9, loc="left")
    return png_bytes(fig)


def _pct(p: float) -> str:
    return f"{100 * p:.3g} %"


def mismatch_png(summary_records: Sequence[dict], controllers: Sequence[str], *, limit: float,
                 statistics: Mapping | None = None) -> bytes:
    """Histograms of the Monte Carlo mismatch per controller, max (left) and RMS (right), log bins, the threshold.

    With ``statistics`` (the ``statistics`` section of ``validation.json``) each
    controller's legend entry gives ``P(mismatch > threshold)`` with its interval,
    and its quantiles are marked (ticks at the top, the design's colour), the
    unmeasured samples (an unbounded mismatch) counted in the legend.
    """
    metrics = (("max_rad", "max"), ("rms_rad", "RMS"))
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6 + 0.18 * len(controllers)), squeeze=False)
    for ax, (metric, label) in zip(axes[0], metrics):
        values = {name: [r["controllers"][name]["mismatch"][metric] for r in summary_records
                         if r["controllers"][name]["mismatch"] is not None] for name in controllers}
        every = [v for vs in values.values() for v in vs if v > 0]
        top = blended_transform_factory(ax.transData, ax.transAxes)
        if every:
            bins = np.logspace(np.log10(min(every)) - 0.1, np.log10(max(max(every), limit)) + 0.1, 40)
            for j, name in enumerate(controllers):
                colour = controller_colour(name, j)
                text = f"{name} ({len(values[name])})"
                if statistics is not None:
                    s = statistics["controllers"][name][metric]
                    e = s["exceedance"]
                    text = (f"{name}: P(> {limit:g}) = {e['exceedances']}/{e['samples']}, "
                            f"{statistics['confidence']:.0%} CI [{_pct(e['low'])}, {_pct(e['high'])}]"
                            + (f", {s['unmeasured']} unmeasured" if s["unmeasured"] else ""))
                    for qi in s["quantiles"]:
                        if qi["estimate"] is not None and qi["estimate"] > 0:
                            ax.plot([qi["estimate"]] * 2, [0.92, 1.0], color=colour, linewidth=1.5, transform=top)
                if values[name]:
                    ax.hist(values[name], bins=bins, histtype="step", linewidth=1.5, color=colour, label=text)
            ax.set_xscale("log")
            ax.set_ylim(0, ax.get_ylim()[1] * 1.15)  # room for the quantile ticks above the histograms
        ax.axvline(limit, color="k", linestyle="--", linewidth=1, label=f"threshold {limit:g} rad")
        ax.set_xlabel(f"{label} |theta_l twin - reduced| over a run (rad)")
        ax.set_ylabel("samples")
        ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.24), frameon=False)
        ax.grid(True, alpha=0.3)
    first = None if statistics is None else next(iter(statistics["controllers"].values()))
    quantiles = ("" if first is None else "; ticks at the top: the quantiles "
                 + ", ".join(f"{q['q']:g}" for q in first["max_rad"]["quantiles"]))
    fig.suptitle("Monte Carlo: mismatch of the reduced linear model (same controller, same loop), every effect on"
                 + quantiles, fontsize=9)
    return png_bytes(fig)


def samples_png(records: Sequence[dict], controllers: Sequence[str]) -> bytes:
    """The samples in the (J_d*, J_l) plane per controller: settling time; failures as crosses."""
    fig, axes = plt.subplots(1, len(controllers), figsize=(4.2 * len(controllers) + 1.0, 3.8), squeeze=False,
                             layout="constrained")
    for ax, name in zip(axes[0], controllers):
        ok = [r for r in records if r["controllers"][name]["twin"]["status"] == "ok"]
        bad = [r for r in records if r["controllers"][name]["twin"]["status"] != "ok"]
        if ok:
            scatter = ax.scatter([r["parameters"]["J_d_star"] for r in ok], [r["parameters"]["J_l"] for r in ok],
                                 c=[r["controllers"][name]["twin"]["metrics"]["settling_time_s"] for r in ok],
                                 cmap="viridis", s=14)
            fig.colorbar(scatter, ax=ax, label="twin settling time (s)", shrink=0.9)
        if bad:
            ax.scatter([r["parameters"]["J_d_star"] for r in bad], [r["parameters"]["J_l"] for r in bad],
                       marker="x", color="red", s=22, label=f"failed ({len(bad)})")
            ax.legend(fontsize=7, loc="upper right")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("J_d* (kg m^2)")
        ax.ticklabel_format(style="sci", scilimits=(-3, 3))
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("J_l (kg m^2)")
    fig.suptitle("Monte Carlo samples on the twin (every effect of the scenario on)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)  # constrained layout: no tight_layout
    plt.close(fig)
    return buf.getvalue()
