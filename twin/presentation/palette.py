"""One colour per controller, shared by the figures and the Rerun review (no plotting imports)."""

from __future__ import annotations

CONTROLLER_COLOURS = {"hinf": "#1f77b4", "hinf_backlash": "#2ca02c", "robust_lq": "#d62728"}
FALLBACK_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def controller_colour(name: str, index: int = 0) -> str:
    """Hex colour of controller ``name``; ``index`` (its place among the run's sorted
    controllers) picks the fallback colour of a controller the palette does not name."""
    return CONTROLLER_COLOURS.get(name, FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)])


def controller_rgb(name: str, index: int = 0) -> tuple[int, int, int]:
    """The same colour as an ``(r, g, b)`` triple of 0-255."""
    hex_colour = controller_colour(name, index)
    return tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
