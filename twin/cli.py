"""The ``belt-twin`` command line: one subcommand per module in ``twin.commands``.

Bad input (a :class:`~twin.errors.ParameterError`) becomes one line on stderr
and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from twin.errors import ParameterError

# Subcommand modules, in the order ``belt-twin --help`` lists them. Each has
# ``register(subparsers)`` which adds its parser and sets ``func(args) -> int``.
COMMAND_MODULES = ("reproduce", "model", "design", "compare", "simulate", "validate", "render", "review",
                   "bench")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="belt-twin",
        description="Digital twin of a belt-drive servo with backlash and friction.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"twin.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``belt-twin``; returns the exit code (0 ok, 1 a threshold failed, 2 bad input)."""
    from twin.gl_backend import check_environment

    try:  # `import mujoco` fails with a traceback on a bad MUJOCO_GL; command modules import it
        check_environment()
    except ParameterError as err:
        print(f"belt-twin: error: {err}", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ParameterError as err:
        print(f"belt-twin {args.command}: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `belt-twin model | head`: the reader left; not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"belt-twin {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
