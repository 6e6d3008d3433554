"""The convergence study's figure: load-angle error against cost, one curve per integrator (matplotlib)."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib

from twin.presentation.png import png_bytes

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CONVERGENCE_FIGURE = "convergence.png"
_COLOURS = {"implicitfast": "#1f77b4", "rk4": "#d62728"}


def convergence_png(document: Mapping) -> bytes:
    """Max (solid) and RMS (dotted) exact-angle error against wall time per simulated second, log-log."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for name, colour in _COLOURS.items():
        pts = sorted((e["cost_s_per_s"], e["exact"]["max_rad"], e["exact"]["rms_rad"], e["step"])
                     for e in document["entries"]
                     if e["integrator"] == name and e["refused"] is None and not e["exact"]["diverged"])
        if not pts:
            continue
        cost, mx, rms, steps = zip(*pts)
        ax.loglog(cost, mx, "o-", color=colour, label=f"{name}: max")
        ax.loglog(cost, rms, "s:", color=colour, alpha=0.7, label=f"{name}: RMS")
        for c, m, h in zip(cost, mx, steps):
            ax.annotate(f"{h:g} s", (c, m), textcoords="offset points", xytext=(4, 4), fontsize=7, color=colour)
    res = document["encoder_resolution_rad"]
    ax.axhline(res, color="grey", lw=0.8, ls="--")
    ax.annotate("one encoder count", (ax.get_xlim()[0], res), xytext=(4, 3), textcoords="offset points",
                fontsize=7, color="grey")
    limit = document.get("monte_carlo_error_limit_rad")
    if limit:
        ax.axhline(limit, color="black", lw=0.8, ls="-.")
        ax.annotate("Monte Carlo limit (1 % of the mismatch threshold)", (ax.get_xlim()[0], limit),
                    xytext=(4, 3), textcoords="offset points", fontsize=7)
    for purpose, marker in (("reference_runs", "*"), ("monte_carlo", "D")):
        choice = document["choices"].get(purpose)
        if choice:
            ax.loglog([choice["cost_s_per_s"]], [choice["error"]["max_rad"]], marker, ms=14, mfc="none",
                      color="black", label=f"chosen for {purpose.replace('_', ' ')}")
    ref = document["reference"]
    ax.set_title(f"Load-angle error against the extrapolated {ref['integrator']} reference 2 y(h/2) - y(h), "
                 f"h = {ref['step']:.3g} s ({len(document['runs'])} closed loops, exact angles)", fontsize=9)
    ax.set_xlabel("cost: CPU s per simulated s of one run (batched, controllers included)")
    ax.set_ylabel("load-angle error (rad)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return png_bytes(fig)
