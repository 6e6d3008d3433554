"""``belt-twin validate``: how far the reduced model is from the twin, which effect costs what,
and whether the controllers hold over the uncertainty; a CI gate.

Runs the scenario's design set (docs/designs.md: by default the
effort-matched designs; ``--design`` stored ones). Writes a run folder
(``validation.json``, ``report.md``, figures, trajectories,
``session.rrd``) and exits 0 when every threshold of the scenario's
``[validation.thresholds]`` holds, 1 when one is exceeded (or the twin and
the reduced model are not consistent), 2 on bad input. An interrupted run
(Ctrl-C, SIGTERM, a crash) resumes from its finished results when started
again with the same scenario.
"""

from __future__ import annotations

from twin.errors import ParameterError
from twin.commands import add_design_argument, add_scenario_argument, designs_from_args, scenario_from_args
from twin.process.executors import ExecutorKind  # light: concurrent.futures and multiprocessing only


def register(sub) -> None:
    p = sub.add_parser("validate", help="model-mismatch validation: consistency, budget, Monte Carlo",
                       description=__doc__)
    add_scenario_argument(p)
    add_design_argument(p)
    p.add_argument("--samples", metavar="N", type=int, default=None,
                   help="Monte Carlo samples, a fixed sample (default: the scenario's validation.monte_carlo.samples, "
                        "100)")
    p.add_argument("--until-decided", action="store_true",
                   help="run the Monte Carlo in batches and stop once every design's question "
                        "([validation.question]: P(max mismatch > mismatch_max_rad) < 1 %% by default) is decided at "
                        "the statistics' confidence (95 %%), at most [validation.question] max_samples; "
                        "not with --samples, a fixed sample")
    p.add_argument("--seed", metavar="S", type=int, default=None,
                   help="Monte Carlo seed (default: the scenario's validation.monte_carlo.seed, 0)")
    p.add_argument("--backend", metavar="NAME", default=None,
                   help="engine backend stepping the Monte Carlo: mujoco-batch (MuJoCo in C on the CPU) or warp "
                        "(MuJoCo Warp on a GPU, pip install -e \".[gpu]\"; docs/validation.md) (default: the "
                        "scenario's validation.monte_carlo.backend, mujoco-batch)")
    p.add_argument("--executor", choices=[k.value for k in ExecutorKind], default=ExecutorKind.LOCAL.value,
                   help="local process pool (default) or a Dask distributed cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="Dask scheduler address (tcp://host:8786); without it --executor dask starts a "
                        "local cluster on 127.0.0.1")
    p.add_argument("--workers", metavar="N", type=int, default=None,
                   help="worker processes of the local pool or local Dask cluster (default: every core; at "
                        "most 4 per core)")
    p.add_argument("--out", metavar="DIR", default="runs/validation", help="run folder (default: runs/validation)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.process.progress import Progress
    from twin.presentation.summary import print_summary
    from twin.engine.backends import check_backend
    from twin.process.executors import check_executor
    from twin.validation.run import check_scenario, validate, with_overrides  # the physics stack: when used
    from twin.validation.summary import validation_summary
    from twin.runs.folder import check_run_folder_target

    scenario = with_overrides(scenario_from_args(args), samples=args.samples, seed=args.seed,
                              until_decided=args.until_decided, backend=args.backend)
    if args.backend is not None:
        check_backend(args.backend, "--backend")  # named as the user wrote it
    check_scenario(scenario)  # bad input first: before the designs are made
    check_executor(args.executor, workers=args.workers, scheduler=args.scheduler)
    check_run_folder_target(args.out)  # a bad --out before the designs' work
    progress = Progress(0, enabled=not args.quiet)
    designs = designs_from_args(args, scenario, on_design=lambda name, d, seconds: progress.note(
        f"{name}: designed ({seconds:.2f} s)"))
    laws = [name for name, d in designs.designs.items() if getattr(d, "law", None) is not None]
    if laws:  # the batched runs run the runtime law u = K x_hat only (controllers.runtime_batch)
        raise ParameterError(f"--design {args.design}: {laws[0]}", "a user's state-space law",
                             "designs with a gain K: validate's batched runs do not run a user's law yet "
                             "(simulate runs it on both plants)")
    # SIGTERM is answered like Ctrl-C by twin.cli for every command (twin.process.interrupts)
    result = validate(scenario, args.out, executor=args.executor, workers=args.workers,
                      scheduler=args.scheduler, progress=progress, designs=designs)
    print_summary(validation_summary(path=result.path, seconds=result.seconds, computed=result.computed,
                                     resumed=result.resumed, document=result.document, designs=designs))
    return result.exit_code
