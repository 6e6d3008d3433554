"""``belt-twin calibrate LOG``: the twin's parameters fitted to a measured log, with 95 % intervals.

LOG is a CSV with the columns ``t, tau, theta_d, theta_l`` (SI units, one row
per control period; other columns ignored, so a run folder's trajectory CSV
is a log): an open-loop log of ``belt-twin excite``'s profile or a closed-loop
run. Writes a folder (atomically): ``scenario.toml`` (the prior with the fitted
values, marked with the source log; every command takes it as ``--scenario``),
``calibration.json``, ``report.md`` (flags the parameters the log does not
identify) and ``figures/``. A bad log is refused with one line naming the
column and the row (exit 2); a fit that does not converge says so with its
best residual (exit 1); neither writes anything.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, scenario_from_args


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="fit the twin's parameters to a measured log", description=__doc__)
    p.add_argument("log", metavar="LOG", help="CSV with t, tau, theta_d, theta_l (SI units)")
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", required=True, help="folder to write")
    p.add_argument("--case", default="nominal",
                   help="inertia case the machine was at when logged (default: nominal)")
    p.add_argument("--parameters", metavar="NAMES", default=None,
                   help="comma-separated parameters to fit (default: the scenario's calibration.parameters)")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    from twin.calibration.fit import FitNotConverged, fit_log
    from twin.calibration.log import read_log
    from twin.calibration.report import (ANGLES_FIGURE, JSON_FILE, REPORT_FILE, RESIDUALS_FIGURE, angles_png,
                                         calibrated_scenario, calibration_document, report_markdown,
                                         residuals_png)
    from twin.calibration.settings import check_parameter_names
    from twin.errors import ParameterError
    from twin.runfolder import SCENARIO_FILE, atomic_run_folder

    prior = scenario_from_args(args)
    try:
        prior.box.case(args.case)
    except ParameterError as err:
        raise ParameterError("--case", err.value, err.expected) from None
    names = None
    if args.parameters is not None:
        names = check_parameter_names("--parameters", [n.strip() for n in args.parameters.split(",") if n.strip()])
    log = read_log(args.log, scenario=prior)
    try:
        with atomic_run_folder(args.out) as run:
            fit = fit_log(prior, log, case=args.case, names=names)
            source = str(log.path)
            doc = calibration_document(fit, source_log=source)
            run.write_scenario(calibrated_scenario(fit, source_log=source))
            run.write_json(JSON_FILE, doc)
            run.write_figure(ANGLES_FIGURE, angles_png(fit))
            run.write_figure(RESIDUALS_FIGURE, residuals_png(fit))
            run.write_text(REPORT_FILE, report_markdown(fit, doc, scenario_file=str(run.final / SCENARIO_FILE)))
            final = run.final
    except FitNotConverged as err:
        print(f"belt-twin calibrate: {err}", file=sys.stderr)
        return 1
    print(summary(doc, final))
    return 0


def summary(doc: dict, folder) -> str:
    """The terminal summary: each parameter with its interval, the residual before and after, the files."""
    lines = [f"calibrated {len(doc['parameters'])} parameters to {doc['source_log']} "
             f"({doc['log']['samples']} samples; {doc['fit']['iterations']} iterations, {doc['fit']['seconds']:.1f} s):"]
    width = max(len(p["scenario_key"]) for p in doc["parameters"].values())
    for p in doc["parameters"].values():
        h = p["half_width_95"]
        interval = f"+- {h:.3g}" if h is not None else "+- inf"
        flag = "" if p["identified"] else "   NOT IDENTIFIED" + (" (bound hit)" if p["bound_hit"] else "")
        lines.append(f"  {p['scenario_key']:<{width}}  {p['estimate']:.5g} {interval} {p['unit']} "
                     f"(prior {p['prior']:.5g}){flag}")
    before, after = doc["residual_rms"]["before"]["counts"], doc["residual_rms"]["after"]["counts"]
    lines.append(f"residual RMS (theta_d, theta_l): prior {before['theta_d']:.3g}, {before['theta_l']:.3g} counts "
                 f"-> calibrated {after['theta_d']:.3g}, {after['theta_l']:.3g} counts "
                 f"(quantization floor {doc['residual_rms']['quantization_floor_counts']:.3g})")
    lines.append(f"wrote {folder} (scenario.toml, calibration.json, report.md, figures/)")
    return "\n".join(lines)
