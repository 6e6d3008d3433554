"""``belt-twin compare``: the paper's three designs and the PID baseline at equal effort, with trade-off fronts.

Every registered controller (the paper's three and the PID baseline, a PI on the
load angle with drive-velocity damping) is compared; the verdicts are the paper's
designs'. Each design is tuned by its tracking weight ``W_e`` alone (every other weight
common) so that the paper's step on the twin at the paper's case peaks at the
torque budget (``[comparison]`` of the scenario; default 0.9 x the torque
limit). Writes ``DIR/scenario.toml``, ``DIR/controllers.json`` (the matched
designs, readable by ``simulate --design``), ``DIR/comparison.json``,
``DIR/metrics.json``, the matched runs' trajectories, ``figures/front_iae_torque.png``
and ``report.md``, atomically.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, scenario_from_args
from twin.process.cores import worker_count


def register(sub) -> None:
    p = sub.add_parser("compare", help="the three designs at equal effort: matched designs and fronts",
                       description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", default="runs/compare", help="run folder (default: runs/compare)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: every core; 1: in this process; at most 4 per core)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.paper.comparison.folder import compare, summary  # the physics and synthesis stack: when used
    from twin.process.progress import Progress
    from twin.presentation.summary import print_summary

    worker_count(args.workers)  # 1 .. 4 x the usable cores: refused before any work
    scenario = scenario_from_args(args)
    progress = Progress(0, enabled=not args.quiet)
    result = compare(scenario, args.out, workers=args.workers, progress=progress)
    print_summary(summary(result))
    return 0
