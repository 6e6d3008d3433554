"""The README's table of subcommands, its times from a recorded ``belt-twin bench``.

Every time the table quotes is a figure of one bench run, recorded in
``docs/bench.json`` (``belt-twin bench --json docs/bench.json``), and the
table's first line says when, at which commit, on which machine and at which
load it was measured: a time is never a number typed by hand, and a table
of an older commit says so. A command the bench does not time says that, with
the figure of the bench it is made of. ``python -m twin.bench.readme
docs/bench.json README.md`` writes the table between :data:`BEGIN` and
:data:`END`; a test checks that the README's table is the one of the recorded
bench and that it has a row for every subcommand ``belt-twin --help`` lists.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from twin.convergence.study import FULL_STUDY_TIME
from twin.presentation.generated import Markers, update_main

BEGIN = "<!-- commands table: generated from docs/bench.json (twin.bench.readme); do not edit -->"
END = "<!-- end of the commands table -->"


#: ``(command, what it does)``, in the order of ``belt-twin --help``.
COMMANDS = (
    ("reproduce", "the main job: the fair comparison, then 3 controllers x 2 plants x 4 cases, verdicts, report, "
                  "figures ([docs/reproduce.md](docs/reproduce.md))"),
    ("model", "print the reduced design model at the four vertices of the inertia box "
              "([docs/model.md](docs/model.md))"),
    ("design", "design and certify the three controllers, write `controllers.json` "
               "([docs/controllers.md](docs/controllers.md))"),
    ("compare", "the designs at equal effort: matched designs and trade-off fronts "
                "([docs/comparison.md](docs/comparison.md))"),
    ("simulate", "one controller on one plant at one case, one run folder ([docs/run-folder.md](docs/run-folder.md))"),
    ("validate", "model-mismatch validation: consistency, budget, Monte Carlo with its answer's confidence "
                 "(`--until-decided` stops once decided); a CI gate ([docs/validation.md](docs/validation.md))"),
    ("render", "render a twin run of a run folder to an MP4, headless "
               "([docs/review-and-render.md](docs/review-and-render.md))"),
    ("review", "open, serve or check a run folder's Rerun recording "
               "([docs/review-and-render.md](docs/review-and-render.md))"),
    ("excite", "the identification excitation to play on the machine ([docs/calibration.md](docs/calibration.md))"),
    ("calibrate", "fit the twin's parameters to a measured log, with 95 % intervals "
                  "([docs/calibration.md](docs/calibration.md))"),
    ("bench", "time every part: synthesis, closed loop, Monte Carlo, `reproduce`, rendering, calibration, the short "
              "commands ([docs/performance.md](docs/performance.md))"),
    ("convergence", "the physics-step study: integrators x steps against a fine reference "
                    "([docs/physics-step.md](docs/physics-step.md))"),
)


def _s(x: float | None) -> str:
    """Seconds as a person writes them: 0.38 s, 31.6 s, 2 min 54 s."""
    if x is None:
        return "not measured"
    if x >= 120:
        minutes, seconds = divmod(round(x), 60)
        return f"{minutes} min {seconds} s"
    return f"{x:.2g} s" if x < 1 else f"{x:.1f} s"


def _command(bench: Mapping, name: str) -> str:
    c = bench.get("commands", {}).get(name)
    if c is None or c["code"] is None:
        return "not timed in this bench"
    return _s(c["seconds"]) if c["seconds"] is not None else f"exited {c['code']} in the bench"


def times(bench: Mapping) -> dict[str, str]:
    """The time cell of every command, from a bench's JSON (:meth:`twin.bench.report.BenchReport.to_dict`)."""
    rp, mc, rd, cb = bench["reproduce"], bench["monte_carlo"], bench["render"], bench["calibration"]
    compare = f"{_s(rp['comparison_s'])}, `reproduce`'s fair comparison"
    review = rp.get("review_check_s")
    return {
        "reproduce": _s(rp["reproduce_s"]),
        "model": _command(bench, "model"),
        "design": f"not timed: its matching is part of `compare` ({compare})",
        "compare": compare,
        "simulate": f"not timed: the design set's matching (part of `compare`), then one run "
                    f"({bench['closed_loop']['twin_s']:.2f} s for {bench['closed_loop']['seconds']:g} s of twin)",
        "validate": f"{_s(mc['command_s'])} at `--samples {mc['command_samples']}`, "
                    f"{_s(mc['command_projected_s'])} projected for 1000",
        "render": f"{rd['video_fps']:.1f} frames/s at {rd['width']}x{rd['height']} with the overlay and H.264",
        "review": "the viewer runs until Ctrl-C; `--check` of the reproduce folder "
                  + ("failed in the bench" if review is None else _s(review)),
        "excite": _command(bench, "excite"),
        "calibrate": f"{_s(cb['fit_s'])} for {cb['parameters']} parameters on a {cb['log_s']:g} s synthetic log",
        "bench": _s(bench["total_s"]),
        "convergence": f"`--quick` {_command(bench, 'convergence --quick')}; the full study {FULL_STUDY_TIME}",
    }


def table(bench: Mapping) -> str:
    """The whole block: the line saying where the times come from, then the table."""
    m = bench["machine"]
    load = ("at an unknown load" if m.get("load_before") is None else
            f"1-minute load average {m['load_before']:.2f} at the start, {m['load_after']:.2f} at the end")
    if bench.get("quick"):
        raise ValueError("a --quick bench times small sizes: record a full `belt-twin bench --json`")
    head = (f"Times measured by one `belt-twin bench` on {m.get('date_utc') or 'an unrecorded date'}, "
            f"commit `{m.get('commit') or 'unknown'}`, {m['cores']} cores of {m['cpu']}, {load} "
            f"(`docs/bench.json`; a later commit may be faster or slower: `belt-twin bench` prints how its "
            f"figures differ from these):")
    cells = times(bench)
    rows = [f"| command | what it does | time on {m['cores']} cores |", "|---|---|---|"]
    rows += [f"| `{name}` | {what} | {cells[name]} |" for name, what in COMMANDS]
    return head + "\n\n" + "\n".join(rows) + "\n"


#: The figures :func:`against_recorded` compares: (label, path in the bench's JSON).
COMPARED = (("reproduce", ("reproduce", "reproduce_s")), ("its fair comparison", ("reproduce", "comparison_s")),
            ("validate --samples N", ("monte_carlo", "command_s")),
            ("calibration", ("calibration", "fit_s")), ("bench", ("total_s",)))


def _get(d: Mapping, path: tuple[str, ...]):
    for k in path:
        d = d[k]
    return d


def against_recorded(now: Mapping, recorded: Mapping) -> list[str]:
    """Lines saying how ``now``'s times differ from the ``recorded`` bench's (the README's): stale shows."""
    m = recorded["machine"]
    load = ("unknown" if m.get("load_before") is None or m.get("load_after") is None
            else f"{m['load_before']:.2f} -> {m['load_after']:.2f}")
    lines = [f"against docs/bench.json (the README's times: {m.get('date_utc')}, commit {m.get('commit')}, "
             f"load {load}):"]
    for label, path in COMPARED:
        try:
            a, b = float(_get(recorded, path)), float(_get(now, path))
        except (KeyError, TypeError, ValueError):
            continue
        lines.append(f"  {label}: {a:.1f} s then, {b:.1f} s now ({100 * (b / a - 1):+.0f} %)")
    return lines


MARKERS = Markers(BEGIN, END, "commands table")


def block_of(text: str, where: str = "text") -> str:
    """The table between the markers of ``text``."""
    return MARKERS.block_of(text, where)


def _bench_table(bench_json: Path) -> str:
    return table(json.loads(Path(bench_json).read_text(encoding="utf-8")))


def main(argv: Sequence[str] | None = None) -> int:
    return update_main(argv, tool="twin.bench.readme", source="BENCH_JSON",
                       make_blocks=lambda path: {MARKERS: _bench_table(path)}, errors=(KeyError,))


if __name__ == "__main__":
    raise SystemExit(main())
