"""``belt-twin design``: synthesize and certify the three controllers, write them to a folder.

The designs are the scenario's design set (docs/designs.md): by default the
effort-matched ones of the fair comparison (``[comparison] reproduce_designs
= "matched"``), the hand-weighted ``[design]`` ones with ``reproduce_designs
= "hand"``. Each design's certificates are printed, each check with ``holds``
or ``FAILS``, then the overall word: ``certified`` only if every check holds
(the design model's certificate and the loop certificate with and without the
friction), else ``NOT CERTIFIED``.

Writes ``DIR/controllers.json`` (per controller: ``state_names``, ``K``,
``sample_time``, ``gamma`` or ``cost_bound``, ``solver_status``, the
``certificate`` and the design-model ``vertices`` ``A, B1, B2, C2, D2``) and
``DIR/scenario.toml`` (the resolved scenario, weights included). ``DIR`` is a
run folder like every other command's (:func:`twin.runs.folder.atomic_run_folder`):
a new or empty folder or an earlier run folder, never a folder of other files;
bad input (exit code 2), an infeasible specification or an interrupt leaves
nothing behind.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, designs_from_args, scenario_from_args


def register(sub) -> None:
    p = sub.add_parser("design", help="design and certify the three controllers (controllers.json)",
                       description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", required=True,
                   help="folder for controllers.json and scenario.toml (created if missing)")
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.design.design_set import CERTIFIED_WORDS, CHECK_WORDS, OUTCOME  # light
    from twin.design.designs import controllers_json  # cvxpy and Clarabel: imported when used
    from twin.runs.folder import CONTROLLERS_FILE, SCENARIO_FILE, atomic_run_folder

    scenario = scenario_from_args(args)
    with atomic_run_folder(args.out) as run:
        designs = designs_from_args(args, scenario)
        run.write_bytes(CONTROLLERS_FILE, controllers_json(designs.designs))
        run.write_scenario(scenario)
        final = run.final
    print(designs.lines()[0])
    for name, d in designs.designs.items():
        bound = "no bound (a tuning rule)" if d.bound is None else f"{d.bound_name} = {d.bound:.6g}"
        solver = "not run" if d.solver is None else d.solver.status
        print(f"{name}: W_e = {d.spec.W_e:.4g}, {bound}, solver {solver}, synthesis {d.synthesis_time:.3f} s")
        for c in designs.checks[name]:
            print(f"  {OUTCOME[c.holds]:<7}  {CHECK_WORDS[c.name]}: {c.detail}")
        failed = "; ".join(f"{CHECK_WORDS[c.name]}: {OUTCOME[c.holds]}" for c in designs.failed_checks(name))
        print(f"  {name}: {CERTIFIED_WORDS[designs.certified(name)]}" + (f" ({failed})" if failed else ""))
    print(f"wrote {final / CONTROLLERS_FILE} and {final / SCENARIO_FILE}")
    return 0
