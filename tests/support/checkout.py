"""Run ``belt-twin`` in a subprocess against the checkout under test, not whatever is installed.

A child process started from a folder outside the checkout imports the ``twin``
the environment has (an installed wheel, an editable install of another tree).
:func:`checkout_env` puts this checkout first on ``PYTHONPATH`` and
:func:`belt_twin_argv` starts ``python -m twin`` with the running interpreter.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The checkout these tests belong to (the folder holding ``twin/`` and ``tests/``).
CHECKOUT = Path(__file__).resolve().parents[2]


def checkout_env(base: dict | None = None, **changes: str) -> dict:
    """``base`` (default: ``os.environ``) with the checkout first on ``PYTHONPATH``, plus ``changes``."""
    env = dict(os.environ if base is None else base)
    env.update(changes)
    rest = env.get("PYTHONPATH", "")
    env["PYTHONPATH"] = str(CHECKOUT) + (os.pathsep + rest if rest else "")
    return env


def belt_twin_argv(*args: str) -> list[str]:
    """``[python, -m, twin, *args]``: the CLI of the checkout (run it with :func:`checkout_env`)."""
    return [sys.executable, "-m", "twin", *args]
