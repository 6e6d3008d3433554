"""``belt-twin convergence``: the physics-step study (integrators x steps against a fine reference).

Writes ``convergence.json`` (every entry: errors in rad and encoder counts,
metric changes, the quantized runs' sensitivity, the cost; the reference and
its halving record; the step chosen per purpose), ``figures/convergence.png``
(error against cost, one curve per integrator), ``scenario.toml`` and
``report.md``, atomically. The full study (every controller, four cases,
eleven steps, an extrapolated RK4 reference from 2.5e-5 s) took ``FULL_STUDY_TIME``;
``--controllers``, ``--cases`` and ``--reference-step`` make smaller ones, and
``--quick`` the smallest that still runs the whole ladder (:data:`QUICK`).
Prints a summary (the reference, the ladder, the step chosen per purpose);
``--json`` prints ``convergence.json`` instead.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, scenario_from_args
from twin.convergence.study import FULL_STUDY_TIME
from twin.errors import ParameterError


#: ``--quick``: every step of the ladder on one run (the first default controller at the paper's case), the
#: reference started at 5e-5 s and not halved further (its one halving still checks it) and the verdict check
#: on one Monte Carlo sample: 37 s of CPU (57 s wall on 2 loaded cores) against the full study's many minutes.
QUICK = {"reference_step": 5e-5, "max_halvings": 0, "subset_samples": 1}
QUICK_HELP = ("a study in under a minute on 2 cores: every step of the ladder, but on one run (the first default "
              "controller at the paper's case, not every controller at four cases), the reference extrapolated "
              "from 5e-5 s instead of 2.5e-5 and not halved further (the one halving that checks it is kept), "
              "and the verdict check on one Monte Carlo sample instead of 6; --controllers, --cases and the "
              "other options given beside it win")


def register(sub) -> None:
    p = sub.add_parser("convergence", help="physics-step study: integrators x steps against a fine reference",
                       description=__doc__.replace("``FULL_STUDY_TIME``", FULL_STUDY_TIME))
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", default="runs/convergence", help="run folder (default: runs/convergence)")
    p.add_argument("--controllers", metavar="NAMES", default=None,
                   help="comma-separated controllers (default: every design)")
    p.add_argument("--cases", metavar="NAMES", default=None,
                   help="comma-separated cases (default: vertex1..vertex4, vertex1 the paper's case)")
    p.add_argument("--reference-step", metavar="S", type=float, default=None,
                   help="step h of the extrapolated RK4 reference 2 y(h/2) - y(h), halved until halving "
                        "changes it by < 1e-6 rad (default 2.5e-5)")
    p.add_argument("--max-halvings", metavar="N", type=int, default=None, help="at most N halvings (default 2)")
    p.add_argument("--subset-samples", metavar="N", type=int, default=None,
                   help="Monte Carlo samples of the verdict check (default 6)")
    p.add_argument("--threads", metavar="N", type=int, default=None, help="mujoco.batch threads (default 1)")
    p.add_argument("--quick", action="store_true", help=QUICK_HELP)
    p.add_argument("--json", action="store_true",
                   help="print convergence.json on stdout instead of the summary (the file is written either way)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def _names(text, name):
    if text is None:
        return None
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise ParameterError(name, text, "a comma-separated list of names")
    return names


def run(args) -> int:
    import json
    import sys
    import time

    from controllers.registry import default_names
    from twin.convergence import StudySettings, run_study
    from twin.presentation.summary import print_summary
    from twin.convergence.figure import CONVERGENCE_FIGURE, convergence_png
    from controllers.registry import controller_names
    from twin.design.designs import design_all
    from twin.process.progress import Progress
    from twin.runs.folder import REPORT_FILE, atomic_run_folder

    scenario = scenario_from_args(args)
    controllers = _names(args.controllers, "--controllers")
    for c in controllers or ():
        if c not in controller_names():
            raise ParameterError("--controllers", c, "names among " + ", ".join(controller_names()))
    cases = _names(args.cases, "--cases")
    for c in cases or ():
        try:
            scenario.box.case(c)
        except ParameterError as err:
            raise ParameterError("--cases", err.value, err.expected) from None
    overrides = {k: v for k, v in (("reference_step", args.reference_step), ("max_halvings", args.max_halvings),
                                   ("subset_samples", args.subset_samples), ("threads", args.threads)) if v is not None}
    if args.quick:
        overrides = {**QUICK, **overrides}
        controllers = controllers or default_names()[:1]
        cases = cases or (scenario.box.paper_case().name,)
    try:
        settings = StudySettings(controllers=controllers, cases=cases, **overrides)
    except ParameterError as err:
        raise ParameterError(f"--{err.name.replace('_', '-')}", err.value, err.expected) from None
    progress = Progress(0, stream=sys.stderr, enabled=not args.quiet)
    start = time.perf_counter()
    with atomic_run_folder(args.out) as run:
        run.write_scenario(scenario)
        designs = design_all(scenario, controllers or None)
        study = run_study(scenario, designs, settings, progress=progress)
        doc = study.document
        run.write_json("convergence.json", doc)
        run.write_figure(CONVERGENCE_FIGURE, convergence_png(doc))
        run.write_text(REPORT_FILE, study_report(doc))
        final = run.final
    if args.json:
        print(json.dumps(doc, indent=1, allow_nan=False))
    else:
        print_summary(convergence_summary(doc, final, seconds=time.perf_counter() - start))
    return 0


def convergence_summary(doc, folder, *, seconds: float):
    """The terminal summary (:mod:`twin.presentation.summary`): the reference, the step chosen per purpose,
    the ladder's errors and costs, the files and what to do with the choice."""
    from twin.presentation.summary import NOT_RUN, FileEntry, MetricTable, Summary, VerdictLine, cell

    ref, choices = doc["reference"], doc["choices"]
    last = ref["halving"][-1] if ref["halving"] else None
    verdicts = [VerdictLine(holds=ref["criterion_met"], subject="reference",
                            text=f"{ref['integrator']} extrapolated at h = {ref['step']:g} s: halving changes the "
                                 f"load angle by {cell(last['change_rad'])} rad (criterion < "
                                 f"{ref['halving_tolerance_rad']:g} rad)" if last else "no halving record")]
    for purpose, words in (("reference_runs", "reference runs"), ("monte_carlo", "Monte Carlo")):
        c = choices.get(purpose)
        if c is None:
            verdicts.append(VerdictLine(holds=NOT_RUN, subject=words, text="no step of the ladder qualifies"))
            continue
        verdicts.append(VerdictLine(holds=None, subject=words,
                                    text=f"{c['integrator']} at {c['step']:g} s: max error "
                                         f"{cell(c['error']['max_rad'])} rad, {cell(c['cost_s_per_s'] * 1e3)} ms per "
                                         f"simulated s ({c['criterion']})"))
    rows = []
    for e in doc["entries"]:
        if e["refused"] or e["exact"]["diverged"]:
            rows.append((e["integrator"], f"{e['step']:g}", "refused" if e["refused"] else "diverged", "-", "-", "-"))
            continue
        x = e["exact"]
        rows.append((e["integrator"], f"{e['step']:g}", cell(x["max_rad"]), cell(x["max_counts"]), cell(x["rms_rad"]),
                     cell(e["cost_s_per_s"] * 1e3)))
    files = (FileEntry("convergence.json", "every entry, the reference and its halving record, the choices"),
             FileEntry("report.md", "the same as tables"),
             FileEntry("figures", "error against cost, one curve per integrator"),
             FileEntry("scenario.toml", "the scenario the study ran"))
    chosen = choices.get("reference_runs")
    steps = ((f'physics_integrator = "{chosen["integrator"]}" and physics_timestep = {chosen["step"]:g} in a '
              "scenario TOML, then belt-twin reproduce --scenario FILE",) if chosen else ())
    return Summary(command="convergence",
                   headline=f"{len(doc['runs'])} run{'s' if len(doc['runs']) != 1 else ''} "
                            f"({', '.join(doc['runs'])}) x {len(doc['entries'])} steps, {doc['duration_s']:g} s each, "
                            f"in {seconds:.1f} s",
                   folder=folder, verdicts=tuple(verdicts),
                   table=MetricTable(title="Ladder (exact angles against the reference)",
                                     header=("integrator", "step (s)", "max error (rad)", "max (counts)",
                                             "RMS (rad)", "CPU ms per simulated s"), rows=tuple(rows)),
                   files=files, next_steps=steps or ("a finer reference (--reference-step) or a longer ladder: "
                                                     "no step of this one keeps today's accuracy",))


def study_report(doc) -> str:
    """``report.md``: the reference, one table row per entry, the choices."""
    ref = doc["reference"]
    lines = [f"# belt-twin convergence: {doc['scenario']}", "",
             f"Reference: {ref['method']} (h = {ref['step']:.4g} s); halving record "
             + "; ".join(f"{h['step']:.4g} s -> {h['halved']:.4g} s changes {h['change_rad']:.3g} rad"
                         for h in ref["halving"])
             + f" (criterion < {ref['halving_tolerance_rad']:g} rad: {'met' if ref['criterion_met'] else 'NOT met'}).",
             "", f"Runs: {', '.join(doc['runs'])}; {doc['duration_s']:g} s each. {doc['note']}", "",
             "| integrator | step (s) | exact max (rad) | exact max (counts) | exact RMS (rad) | max at | "
             "quantized: parted runs, earliest (s), largest (counts) | quantized metrics within tolerances | "
             "cost (CPU ms per simulated s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for e in doc["entries"]:
        if e["refused"]:
            lines.append(f"| {e['integrator']} | {e['step']:g} | refused: {e['refused']} | | | | | | |")
            continue
        x, q, m = e["exact"], e["quantized_sensitivity"], e["quantized_metrics"]
        if x["diverged"]:
            lines.append(f"| {e['integrator']} | {e['step']:g} | diverged | | | | | | |")
            continue
        early = "-" if q["earliest_parting_s"] is None else f"{q['earliest_parting_s']:.3f}"
        lines.append(f"| {e['integrator']} | {e['step']:g} | {x['max_rad']:.3g} | {x['max_counts']:.3g} | "
                     f"{x['rms_rad']:.3g} | {x['max_at']['run']} t = {x['max_at']['t']:.3f} | "
                     f"{q['runs_parted']}/{q['runs']}, {early}, {q['largest_counts']:.3g} | "
                     f"{'yes' if not m['diverged'] and m['within_tolerances'] else 'no'} | "
                     f"{e['cost_s_per_s'] * 1e3:.3g} |")
    lines += ["", "Choices:", "", "```json", __import__("json").dumps(doc["choices"], indent=1), "```", ""]
    return "\n".join(lines)
