"""``belt-twin reproduce``: the main job on the embedded defaults (the paper's scenario).

Designs ``hinf``, ``hinf_backlash`` and ``robust_lq`` at equal effort (the fair
comparison, ``belt-twin compare``; the scenario's design set, docs/designs.md;
``--design`` runs stored designs, their loop certificates recomputed), runs each on the twin and
on the reduced model at the four vertices of the inertia polytope (``vertex1``,
both inertias at their minimum, is the paper's case), prints the verdicts, the
key metrics and where the files went, and writes the run folder: scenario, controllers, metrics, trajectories, the
paper's Figures 5-8, the mismatch figures, ``report.md`` and ``session.rrd``.
"""

from __future__ import annotations

from twin.commands import add_design_argument, add_scenario_argument, designs_from_args, scenario_from_args
from twin.process.cores import worker_count


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="the main job: three controllers x two plants x four cases",
                       description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", default="runs/paper", help="run folder (default: runs/paper)")
    p.add_argument("--video", action="store_true", help="also render the twin runs at the paper's case to MP4")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the fair comparison (default: every core; 1: in this process; "
                        "at most 4 per core)")
    add_design_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.process.progress import Progress
    from twin.paper.reproduce import (reproduce, reproduce_summary)  # the physics and synthesis stack: when used
    from twin.presentation.summary import print_summary

    worker_count(args.workers)  # 1 .. 4 x the usable cores: refused before any work
    scenario = scenario_from_args(args)
    designs = None  # the scenario's: resolved from the comparison reproduce runs (twin.paper.design_set)
    if args.design is not None or args.allow_uncertified:  # checked (loop certificate recomputed) before anything runs
        designs = designs_from_args(args, scenario)
    result = reproduce(scenario, args.out, video=args.video, progress=Progress(0, enabled=not args.quiet),
                       designs=designs, workers=args.workers)
    print_summary(reproduce_summary(result, label=scenario.box.label(result.paper_case)))
    return 0
