"""``belt-twin bench``: how fast the twin, the reduced model, the synthesis, the Monte Carlo sweep,
``reproduce`` and the renderer are, measured in one process and one run (:mod:`twin.bench`).

Prints a table (measurement, figure, target) and, with ``--json FILE``, writes
every figure to FILE. ``--quick`` runs every measurement on small sizes (CI);
the targets are checked on the full sizes only. The exit code is 0 whether or
not a target is met: the bench measures, it does not gate.
"""

from __future__ import annotations

import json
from pathlib import Path

from twin.commands import add_scenario_argument, scenario_from_args
from twin.errors import ParameterError
from twin.process.cores import worker_count
from twin.scenario.tomlio import check_writable_folder, write_bytes_atomic


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks: closed loop, synthesis, Monte Carlo, reproduce, rendering",
                       description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--quick", action="store_true", help="every measurement on small sizes (CI)")
    p.add_argument("--json", metavar="FILE", default=None, help="also write every figure to FILE (JSON)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the all-cores Monte Carlo (default: every local core; at most 4 per core)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args) -> int:
    out = None
    if args.json is not None:
        out = Path(args.json)
        if not out.parent.is_dir():
            raise ParameterError("--json", args.json, "a file in an existing folder")
        if out.is_dir():
            raise ParameterError("--json", args.json, "a file, not a folder")
        check_writable_folder(out.parent, name="--json", value=args.json)  # before the bench, not after it
    worker_count(args.workers)  # 1 .. 4 x the usable cores: refused before any work
    from twin.bench import bench_table, run_bench  # the physics and synthesis stack: imported when used
    from twin.process.progress import Progress

    scenario = scenario_from_args(args)
    report = run_bench(scenario, quick=args.quick, workers=args.workers,
                       progress=Progress(0, enabled=not args.quiet))
    print(bench_table(report), end="")
    recorded = Path(__file__).resolve().parents[2] / "docs" / "bench.json"
    if not args.quick and recorded.is_file():  # a checkout: how far the README's times are from these
        from twin.bench.readme import against_recorded

        try:
            print("\n".join(["", *against_recorded(report.to_dict(), json.loads(recorded.read_text()))]))
        except (ValueError, KeyError):
            print(f"\n{recorded}: not a bench's JSON (not compared)")
    if out is not None:
        text = json.dumps(report.to_dict(), indent=1, allow_nan=False) + "\n"
        write_bytes_atomic(text.encode(), out)
        print(f"wrote {out}")
    return 0
