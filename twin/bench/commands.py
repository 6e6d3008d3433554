"""Commands bench: the short subcommands timed whole, as a user types them (``twin.cli.main``).

``model``, ``excite`` and ``convergence --quick`` on the bench's scenario,
and ``review --check`` of the folder the reproduce bench wrote
(:func:`twin.bench.reproduce.bench_reproduce` times it there). Each is one
``python -m twin ...`` in a fresh process, as a user's command starts (the
interpreter and the imports included), its output swallowed, wall time from
:func:`time.perf_counter`; a command that does not exit 0 is recorded with
its exit code, never as a time. ``quick`` (CI) times ``model`` alone: the
others are ``None``, not run.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from twin.process.children import ChildGroup
from twin.scenario import Scenario, save_scenario


@dataclass(frozen=True)
class CommandTime:
    """One subcommand, timed whole: ``seconds`` when it exited 0, else ``None`` with its exit ``code``."""

    command: str  # as typed, without paths
    seconds: float | None
    code: int | None  # None: not run (quick)


def time_command(argv: list[str], *, timeout: float = 900.0) -> tuple[float | None, int]:
    """``(seconds, exit code)`` of ``belt-twin ARGV`` in a fresh process, its output swallowed."""
    t0 = time.perf_counter()
    with ChildGroup([sys.executable, "-m", "twin", *argv], stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL) as child:  # ends with the bench, whichever way it ends
        try:
            child.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pass
        code = child.stop()
    seconds = time.perf_counter() - t0
    return (seconds if code == 0 else None), code


def bench_commands(scenario: Scenario, *, quick: bool) -> tuple[CommandTime, ...]:
    """``model``; unless ``quick`` also ``excite`` and ``convergence --quick`` (temporary folders)."""
    out = []
    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        scenario_file = Path(tmp) / "scenario.toml"
        save_scenario(scenario, scenario_file)
        given = ["--scenario", str(scenario_file)]
        plans = [("model", ["model", *given])]
        plans += [("excite", ["excite", *given, "--out", str(Path(tmp) / "excite")]),
                  ("convergence --quick", ["convergence", *given, "--quick", "--quiet",
                                           "--out", str(Path(tmp) / "convergence")])]
        for i, (name, argv) in enumerate(plans):
            if quick and i > 0:
                out.append(CommandTime(name, None, None))
                continue
            seconds, code = time_command(argv)
            out.append(CommandTime(name, seconds, code))
    return tuple(out)
