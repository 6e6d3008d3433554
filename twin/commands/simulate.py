"""``belt-twin simulate``: one controller on one plant at one case, into a run folder.

The controller is the scenario's design set's (docs/designs.md): by default
the effort-matched design of the fair comparison, the hand-weighted
``[design]`` one with ``[comparison] reproduce_designs = "hand"``, or read
from ``--design DIR/controllers.json`` (written by ``design``, ``compare`` or
``reproduce``; its state names and sample time must fit the scenario, its loop
certificate is recomputed: a loop that is not certified is refused unless
``--allow-uncertified``). Writes ``scenario.toml``, ``controllers.json`` (the
one design), ``metrics.json`` (with the design set), the trajectory CSV,
``report.md`` and ``session.rrd``, atomically, and prints a summary: the design
set, whether the design is certified, the step metrics with their units, the
files and what to run next (review, render, compare).
"""

from __future__ import annotations

from twin.commands import add_design_argument, add_scenario_argument, designs_from_args, scenario_from_args
from twin.errors import ParameterError


def register(sub) -> None:
    p = sub.add_parser("simulate", help="one controller on one plant at one case", description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--controller", required=True, help="a registered controller: hinf, hinf_backlash, robust_lq or pid")
    p.add_argument("--plant", required=True, help="twin or reduced")
    p.add_argument("--case", required=True, help="vertex1..vertex4 (vertex1: the paper's case)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="run folder (default: runs/<controller>__<plant_kind>__<case>)")
    add_design_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from controllers.registry import controller_names
    from twin.design.designs import controllers_json
    from twin.engine.loop import as_plant_kind
    from twin.engine.scalar import run_closed_loop
    from twin.runs.metrics import trajectory_metrics
    from twin.presentation.summary import print_summary
    from twin.paper.report import metrics_section
    from twin.review import write_session
    from twin.runs.folder import CONTROLLERS_FILE, REPORT_FILE, RunKey, atomic_run_folder, check_run_folder_target

    if args.controller not in controller_names() and getattr(args, "design", None) is None:
        raise ParameterError("--controller", args.controller, "one of " + ", ".join(controller_names()))
    try:
        kind = as_plant_kind(args.plant)
    except ParameterError as err:
        raise ParameterError("--plant", err.value, err.expected) from None
    scenario = scenario_from_args(args)
    try:
        case = scenario.box.case(args.case)
    except ParameterError as err:
        raise ParameterError("--case", err.value, err.expected) from None
    key = RunKey(args.controller, kind.value, case.name)
    out = f"runs/{key.stem}" if args.out is None else args.out  # --out "": refused, not the default
    check_run_folder_target(out)  # a bad --out before the design's work
    designs = designs_from_args(args, scenario, [args.controller])  # refused before the folder is made
    with atomic_run_folder(out) as run:
        run.write_scenario(scenario)
        design = designs.designs[args.controller]
        run.write_bytes(CONTROLLERS_FILE, controllers_json(designs.designs))
        traj = run_closed_loop(scenario=scenario, design=design, plant_kind=kind, case=case)
        run.write_trajectory(traj, controller=key.controller, plant_kind=key.plant_kind, case=key.case)
        metrics = {key: trajectory_metrics(traj)}
        run.write_metrics(metrics, designs)
        run.write_text(REPORT_FILE, "\n".join(
            [f"# belt-twin simulate: {args.controller} on the {kind.value} at {case.name}", "",
             *designs.report_section()] + metrics_section(metrics, [case.name])[1:]) + "\n")
        write_session(run.partial, title=run.final.name)
        final = run.final
    print_summary(simulate_summary(key, metrics[key], designs, final))
    return 0


def simulate_summary(key, metrics, designs, folder):
    """The terminal summary (:mod:`twin.presentation.summary`): the design set, the certificate, the
    step metrics with their units, the files and what to run next."""
    from twin.presentation.summary import FileEntry, MetricTable, Summary, VerdictLine, cell
    from twin.runs.folder import CONTROLLERS_FILE, METRICS_FILE, REPORT_FILE
    from twin.design.design_set import CHECK_WORDS, OUTCOME
    from twin.runs.metrics import METRIC_WORDS

    name = key.controller
    failed = designs.failed_checks(name)
    certificate = VerdictLine(holds=designs.certified(name), subject=name,
                              text="certified: every check of the design holds" if not failed else
                              "not certified: " + "; ".join(f"{CHECK_WORDS[c.name]} {OUTCOME[c.holds]}"
                                                            for c in failed) + " (Designs above)")
    values = metrics.to_dict()
    rows = tuple((words, "not settled" if values[k] is None else cell(values[k], 4), unit)
                 for k, (words, unit) in METRIC_WORDS.items())
    files = (FileEntry(REPORT_FILE, "the design set and the metrics"),
             FileEntry(METRICS_FILE, "the step metrics, with the design set"),
             FileEntry(CONTROLLERS_FILE, "the design run (gains, certificates): simulate --design reads it"),
             FileEntry("trajectories", "the run, one row per control period"),
             FileEntry("session.rrd", "the Rerun recording"),
             FileEntry("scenario.toml", "the scenario, every parameter resolved"))
    render = (f"belt-twin render {folder}" if key.plant_kind == "twin" else
              f"belt-twin simulate --controller {name} --plant twin --case {key.case} (a video needs a twin run)")
    return Summary(command="simulate", headline=f"{name} on the {key.plant_kind} at {key.case}", folder=folder,
                   designs=designs.lines(), verdicts=(certificate,),
                   table=MetricTable(title="Step metrics", header=("metric", "value", "unit"), rows=rows),
                   files=files,
                   next_steps=(f"belt-twin review {folder}", render,
                               "belt-twin compare (every controller at equal effort)"))
