"""Reproduce bench: the whole ``reproduce`` and the Rerun logging's share of it."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from twin.bench.timing import timed
from twin.scenario import Scenario


@dataclass(frozen=True)
class ReproduceBench:
    """The whole :func:`~twin.paper.reproduce.reproduce` and the Rerun logging's share of it."""

    seconds: float  # simulated per run
    runs: int
    reproduce_s: float
    comparison_s: float  # the fair comparison inside it (matching, runs, fronts)
    session_s: float  # write_session of the same run folder, timed on its own
    session_share: float  # session_s / reproduce_s
    session_bytes: int  # size of the recording
    review_check_s: float | None = None  # ``belt-twin review FOLDER --check`` of the same folder (None: it failed)


def bench_reproduce(scenario: Scenario, *, workers: int | None = None) -> ReproduceBench:
    """One :func:`~twin.paper.reproduce.reproduce` into a temporary folder, then its Rerun logging alone.

    ``workers`` as ``belt-twin reproduce`` runs it (every core by default).
    """
    from twin.paper.reproduce import reproduce
    from twin.review import write_session

    with tempfile.TemporaryDirectory(prefix="belt-twin-bench-") as tmp:
        out = Path(tmp) / "run"
        seconds, result = timed(lambda: reproduce(scenario, out, workers=workers))
        rrd = Path(tmp) / "session.rrd"
        session_s, _ = timed(lambda: write_session(result.path, out=rrd, title=result.path.name))
        size = rrd.stat().st_size
        from twin.bench.commands import time_command

        review_s, _ = time_command(["review", str(result.path), "--check"])
    return ReproduceBench(seconds=scenario.duration, runs=result.runs, reproduce_s=seconds,
                          comparison_s=result.comparison_seconds, session_s=session_s,
                          session_share=session_s / seconds, session_bytes=size, review_check_s=review_s)
