"""``belt-twin model``: the design model at each vertex of the inertia polytope."""

from __future__ import annotations

import json

import numpy as np

from twin.commands import add_scenario_argument, scenario_from_args
from twin.reduced.model import STATE_NAMES, belt_mode
from twin.reduced.polytope import vertex_models


def register(sub) -> None:
    p = sub.add_parser("model", help="print the reduced design model at each polytope vertex",
                       description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=run)


def model_report(scenario) -> dict:
    """The ``--json`` object: state names and, per vertex, inertias and ``A, B1, B2, C``."""
    vertices = []
    for case, m in zip(scenario.box.vertices(), vertex_models(scenario.plant, scenario.box)):
        wn, zeta = belt_mode(scenario.plant, m.J_d_star, m.J_l)
        vertices.append({"name": case.name, **m.to_dict(),
                         "poles": [[p.real, p.imag] for p in m.poles()],
                         "belt_mode_rad_s": wn, "belt_mode_damping": zeta})
    return {"state_names": list(STATE_NAMES), "vertices": vertices}


def run(args) -> int:
    report = model_report(scenario_from_args(args))
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print("state x = [" + ", ".join(report["state_names"]) + "], u = tau (N m), w = d_alpha (rad)")
    with np.printoptions(precision=5, linewidth=120, suppress=False):
        for v in report["vertices"]:
            print(f"\n{v['name']}: J_d* = {v['J_d']:.4g} kg m^2, J_l = {v['J_l']:.4g} kg m^2")
            for key in ("A", "B1", "B2", "C"):
                print(f"{key} =\n{np.array(v[key])}")
            poles = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in v["poles"])
            print(f"poles: {poles}")
            print(f"belt mode: {v['belt_mode_rad_s']:.4g} rad/s "
                  f"({v['belt_mode_rad_s'] / (2 * np.pi):.4g} Hz), damping {v['belt_mode_damping']:.4g}")
    return 0
