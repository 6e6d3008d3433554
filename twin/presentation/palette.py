"""One colour per controller, shared by the figures and the Rerun review (no plotting imports).

A registered controller's colour is its kind's (:mod:`controllers.registry`); a name the
registry does not know (a stored file's) takes a fallback colour.
"""

from __future__ import annotations

from controllers.registry import controller_kind, controller_names

FALLBACK_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def controller_colour(name: str, index: int = 0) -> str:
    """Hex colour of controller ``name``; ``index`` (its place among the run's sorted
    controllers) picks the fallback colour of a controller the registry does not name."""
    if name in controller_names():
        return controller_kind(name).colour
    return FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)]


def controller_rgb(name: str, index: int = 0) -> tuple[int, int, int]:
    """The same colour as an ``(r, g, b)`` triple of 0-255."""
    hex_colour = controller_colour(name, index)
    return tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))
