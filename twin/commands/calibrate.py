"""``belt-twin calibrate LOG``: the twin's parameters fitted to a measured log, with 95 % intervals.

LOG is a CSV with the columns ``t, tau, theta_d, theta_l`` (SI units, one row
per control period; other columns ignored, so a run folder's trajectory CSV
is a log): an open-loop log of ``belt-twin excite``'s profile or a closed-loop
run. Writes a folder (atomically): ``scenario.toml`` (the prior with the fitted
values, marked with the source log; every command takes it as ``--scenario``),
``calibration.json``, ``report.md`` (flags the parameters the log does not
identify) and ``figures/``. Before any parameter is called identified, the
fit is tested for convergence (the decrease a further Gauss-Newton step
predicts, as a chi-square) and its residual against the log's noise floor
and for whiteness (docs/calibration.md): a fit that has not converged, or a
model that does not explain the log (a misfit), has none of its parameters
identified, and exits 1 (the folder holds the report and figures, no
``scenario.toml``).

Exit codes: 0 done, the fit converged and the model explains the log; 1 a
check failed: not converged, a misfit, or an optimizer that ran out of
iterations (said with its best residual, nothing written); 2 a bad log (one line naming the column and the row, nothing
written) or a bad argument.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, scenario_from_args


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit the twin's parameters to a measured log", description=__doc__)
    p.add_argument("log", metavar="LOG", help="CSV with t, tau, theta_d, theta_l (SI units)")
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", required=True, help="folder to write")
    p.add_argument("--case", default=None,
                   help="inertia case the machine was at when logged (default: vertex1, the paper's case)")
    p.add_argument("--parameters", metavar="NAMES", default=None,
                   help="comma-separated parameters to fit (default: the scenario's calibration.parameters)")
    p.add_argument("--quiet", action="store_true", help="no progress lines (one per optimizer iteration)")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys
    from pathlib import Path

    from twin.calibration.fit import FitNotConverged, fit_log
    from twin.calibration.log import read_log
    from twin.calibration.report import (ANGLES_FIGURE, JSON_FILE, REPORT_FILE, RESIDUALS_FIGURE, angles_png,
                                         calibrated_scenario, calibration_document, report_markdown,
                                         residuals_png, trusted)
    from twin.scenario.calibration_settings import check_parameter_names
    from twin.errors import ParameterError
    from twin.runs.folder import SCENARIO_FILE, atomic_run_folder
    from twin.presentation.summary import print_summary
    from twin.process.progress import Progress

    prior = scenario_from_args(args)
    case = prior.box.paper_case().name if args.case is None else args.case
    try:
        prior.box.case(case)
    except ParameterError as err:
        raise ParameterError("--case", err.value, err.expected) from None
    names = None
    if args.parameters is not None:
        names = check_parameter_names("--parameters", [n.strip() for n in args.parameters.split(",") if n.strip()])
    log = read_log(args.log, scenario=prior)
    progress = Progress(0, enabled=not args.quiet)
    progress.note(f"calibrate: fitting {', '.join(names or prior.calibration.parameters)} to {len(log)} samples "
                  "(one line per optimizer iteration)")
    try:
        with atomic_run_folder(args.out) as run:
            fit = fit_log(prior, log, case=case, names=names, progress=None if args.quiet else progress.note)
            source = str(Path(log.path).resolve())
            doc = calibration_document(fit, source_log=source)
            explained = trusted(doc)
            if explained:  # a misfit's or an unconverged fit's values are no calibration
                run.write_scenario(calibrated_scenario(fit, source_log=source))
            run.write_json(JSON_FILE, doc)
            run.write_figure(ANGLES_FIGURE, angles_png(fit))
            run.write_figure(RESIDUALS_FIGURE, residuals_png(fit))
            run.write_text(REPORT_FILE, report_markdown(fit, doc, scenario_file=str(run.final / SCENARIO_FILE)))
            final = run.final
    except FitNotConverged as err:
        print(f"belt-twin calibrate: {err}", file=sys.stderr)
        return 1
    print_summary(calibration_summary(doc, final))
    return 0 if explained else 1


def calibration_summary(doc: dict, folder):
    """The terminal summary (:mod:`twin.presentation.summary`): whether the model explains the log, each
    parameter identified or not, the fitted values with their intervals, the residual before and after,
    the files."""
    from twin.presentation.summary import FileEntry, MetricTable, Summary, VerdictLine, cell

    from twin.calibration.report import trusted

    adequacy, converged = doc["adequacy"], doc["convergence"]
    explained = trusted(doc)
    verdicts = [VerdictLine(holds=converged["converged"], subject="fit", text=converged["message"]),
                VerdictLine(holds=adequacy["model_explains_log"], subject="model", text=adequacy["message"])]
    rows = []
    for p in doc["parameters"].values():
        rel = p["relative_half_width"]
        why = "the model does not explain the log" if not adequacy["model_explains_log"] else (
            "the fit has not converged" if not converged["converged"] else (
            "on a bound of its search range" if p["bound_hit"] else (
                "no finite interval" if rel is None else f"95 % half-width {100 * rel:.2g} % of the estimate")))
        # identified is a finding (holds); not identified is information, not a failed check
        verdicts.append(VerdictLine(holds=True if p["identified"] else None, subject=p["scenario_key"],
                                    text=("identified: " if p["identified"] else "not identified: ") + why))
        h = p["half_width_95"]
        rows.append((p["scenario_key"], cell(p["prior"], 4), cell(p["estimate"], 5),
                     "inf" if h is None else cell(h, 3), p["unit"]))
    before, after = doc["residual_rms"]["before"]["counts"], doc["residual_rms"]["after"]["counts"]
    fitted = f"{len(rows)} parameter{'' if len(rows) == 1 else 's'} fitted"
    headline = (f"{fitted} to {doc['source_log']} ({doc['log']['samples']} samples) in "
                f"{doc['fit']['seconds']:.1f} s{_untrusted(doc)}; residual RMS (theta_d, theta_l) "
                f"{cell(before['theta_d'])}, {cell(before['theta_l'])} -> {cell(after['theta_d'])}, "
                f"{cell(after['theta_l'])} counts "
                f"(quantization floor {cell(doc['residual_rms']['quantization_floor_counts'])})")
    files = (FileEntry("scenario.toml", "the prior with the fitted values: --scenario for every command"),
             FileEntry("calibration.json", "estimates, 95 % intervals, correlations, residuals, convergence, adequacy"),
             FileEntry("report.md", "both checks, the table and the parameters the log does not identify"),
             FileEntry("figures", "measured vs prior vs calibrated angles, residuals"))
    return Summary(command="calibrate", headline=headline, folder=folder, verdicts=tuple(verdicts),
                   table=MetricTable(title="Fitted values", header=("parameter", "prior", "estimate",
                                                                    "95 % half-width", "unit"),
                                     rows=tuple(rows)),
                   files=files,
                   next_steps=(f"belt-twin validate --scenario {folder}/scenario.toml",) if explained else ())


def _untrusted(doc: dict) -> str:
    """The headline's mark of a fit that is no calibration."""
    marks = [mark for mark, failed in (("MISFIT", not doc["adequacy"]["model_explains_log"]),
                                       ("NOT CONVERGED", not doc["convergence"]["converged"])) if failed]
    return f": {', '.join(marks)}" if marks else ""
