"""The ``belt-twin`` command line: one subcommand per module in ``twin.commands``.

Bad input (a :class:`~twin.errors.ParameterError`) becomes one line on stderr
and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from twin.commands.helptext import PlainArgumentParser
from twin.errors import DIVERGED_EXIT_CODE, ParameterError, RunDiverged

# Subcommand modules, in the order ``belt-twin --help`` lists them. Each has
# ``register(subparsers)`` which adds its parser and sets ``func(args) -> int``.
COMMAND_MODULES = ("reproduce", "model", "design", "compare", "simulate", "validate", "render", "review",
                   "excite", "calibrate", "bench", "convergence")


def version() -> str:
    """The installed distribution's version (``belt-twin --version``)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as distribution_version

    try:
        return distribution_version("belt-twin")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered; help texts as plain text."""
    parser = PlainArgumentParser(
        prog="belt-twin",
        description="Digital twin of a belt-drive servo with backlash and friction.",
    )
    parser.add_argument("--version", action="version", version=f"belt-twin {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=PlainArgumentParser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"twin.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``belt-twin``; returns the exit code (docs/faults.md).

    0 ok, 1 a threshold failed, 2 bad input, 3 a run diverged, 130 interrupted
    (SIGINT or SIGTERM). Every failure is one line on stderr; library warnings
    are held back until the command has succeeded (:mod:`twin.process.library_output`).
    """
    from twin.render.gl_backend import check_environment, drop_empty_setting
    from twin.process.interrupts import signal_name, signals_as_interrupt
    from twin.process.library_output import held_library_messages

    drop_empty_setting(os.environ)  # MUJOCO_GL="" means unset (EGL, then OSMesa), not GLFW
    # one BLAS thread, here and in the workers: importing twin set it (twin.process.blas)
    try:  # `import mujoco` fails with a traceback on a bad MUJOCO_GL; command modules import it
        check_environment()
    except ParameterError as err:
        print(f"belt-twin: error: {err}", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with signals_as_interrupt(), held_library_messages():
            return int(args.func(args) or 0)
    except ParameterError as err:
        print(f"belt-twin {args.command}: error: {err}", file=sys.stderr)
        return 2
    except RunDiverged as err:
        print(f"belt-twin {args.command}: error: {err}; nothing written", file=sys.stderr)
        return DIVERGED_EXIT_CODE
    except BrokenPipeError:  # `belt-twin model | head`: the reader left; not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt as err:
        print(f"belt-twin {args.command}: interrupted ({signal_name(err)})", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
