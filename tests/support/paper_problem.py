"""The paper scenario's design problems as plain matrices, for the tests of ``controllers`` alone.

``paper_problem.npz`` beside this module holds what the design pass
(:func:`twin.design.problem.design_problem` on the embedded paper scenario)
hands to ``controllers``: per model kind (``friction``: ``hinf``'s six-state
models; ``rigid``: the four-state models of ``hinf_backlash`` and
``robust_lq``) the design model at the vertices, on the interior grid and on
the loop certificate's dense grid; the loop's plants (at rest with the
friction linearized, and without it); the scalars (sample time, torque limit,
reference, encoder resolution, bristle poles and curves, the loop's decay
rate). The controllers' tests read it here and import no ``twin``;
tests/design/test_paper_problem.py checks the file against the design pass,
bit for bit, and :func:`write` rewrites it (``python -m support.paper_problem``
from ``tests/``).
"""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path

import numpy as np

from controllers.augmentation import DesignModel, servo_model
from controllers.design import Design, design
from controllers.registry import controller_kind
from controllers.loop_certificate import LoopPlant, OperatingPoint, certify_loop
from controllers.runtime import BristleCurve, VelocitySource
from controllers.spec import DesignSpec

FILE = Path(__file__).with_name("paper_problem.npz")
FIELDS = ("A", "B1", "B2", "C")
SETS = ("vertices", "grid", "dense_grid", "friction_free")
CURVE_FIELDS = ("sigma0", "coulomb", "static", "stribeck_velocity", "stribeck_exponent")
SCALARS = ("sample_time", "torque_limit", "reference", "encoder_resolution", "min_decay_rate")
BRISTLE_POLES = "bristle_poles"


def _kind(name: str) -> str:
    return "friction" if controller_kind(name).friction_states else "rigid"


@cache
def _data() -> dict[str, np.ndarray]:
    with np.load(FILE) as f:
        return {k: f[k] for k in f.files}


def _models(key: str) -> list[DesignModel]:
    d = _data()
    return [DesignModel(*(d[f"{key}/{f}"][i] for f in FIELDS)) for i in range(d[f"{key}/A"].shape[0])]


def _names(key: str) -> list[str]:
    return [str(n) for n in _data()[f"{key}/names"]]


def scalar(name: str) -> float:
    """One of :data:`SCALARS` of the paper scenario."""
    return float(_data()[name])



def bristle_poles() -> tuple[float, float]:
    """``(a_d, a_l)``, 1/s: the linearization gains of the friction design."""
    return tuple(float(p) for p in _data()[BRISTLE_POLES])


def bristle_curves() -> tuple[BristleCurve, BristleCurve]:
    """The plant's LuGre bristle curves (drive, load)."""
    rows = _data()["bristle_curves"]
    return tuple(BristleCurve(**dict(zip(CURVE_FIELDS, map(float, row)))) for row in rows)


def vertices(name: str) -> list[DesignModel]:
    """The design model of ``name`` at the four vertices of the inertia box."""
    return _models(f"{_kind(name)}/vertices")


def dense_grid(name: str) -> list[DesignModel]:
    """The design model of ``name`` on the loop certificate's dense grid."""
    return _models(f"{_kind(name)}/dense_grid")


def dense_servo_models(name: str) -> list:
    """The servo-augmented dense grid of ``name`` (the true worst case's points)."""
    return [servo_model(m) for m in dense_grid(name)]


def synthesis_arguments(name: str, spec: DesignSpec | None = None) -> dict:
    """The keyword arguments of :func:`controllers.design.design` for ``name`` (``spec`` default: the paper's)."""
    kind, friction = _kind(name), controller_kind(name).friction_states
    return dict(vertices=vertices(name), grid=_models(f"{kind}/grid"), spec=DesignSpec() if spec is None else spec,
                sample_time=scalar("sample_time"), torque_limit=scalar("torque_limit"),
                reference=scalar("reference"), encoder_resolution=scalar("encoder_resolution"),
                bristle_poles=bristle_poles() if friction else None, vertex_names=_names(f"{kind}/vertices"),
                grid_names=_names(f"{kind}/grid"), friction_free=_models(f"{kind}/friction_free") if friction else None,
                dense_grid=dense_grid(name))


def _plants(key: str) -> list[LoopPlant]:
    d = _data()
    return [LoopPlant(n, d[f"{key}/A"][i], d[f"{key}/B"][i]) for i, n in enumerate(_names("loop/names"))]


def loop_law(design_: Design) -> dict:
    """The arguments of ``certify_loop`` for ``design_``'s runtime law, as the paper scenario runs it."""
    return dict(K=design_.K, state_names=design_.state_names, sample_time=design_.sample_time,
                bristle_poles=design_.bristle_poles, velocity=VelocitySource.ESTIMATED,
                velocity_filter_time_constant=design_.velocity_filter_time_constant,
                bristle_friction=bristle_curves(), operating_points=(OperatingPoint("rest", (0.0, 0.0)),),
                plants={"rest": _plants("loop/rest")}, friction_free=_plants("loop/friction_free"),
                min_decay_rate=scalar("min_decay_rate"))


def paper_design(name: str, *, spec: DesignSpec | None = None, loop: bool = True, **options) -> Design:
    """``name`` designed by ``controllers`` alone on the paper's problem, with its loop certificate if ``loop``."""
    d = design(name, **synthesis_arguments(name, spec), **options)
    return dataclasses.replace(d, loop_certificate=certify_loop(**loop_law(d))) if loop else d


def arrays() -> dict[str, np.ndarray]:
    """The file's arrays as the design pass builds them today (imports ``twin``: for :func:`write` and its test)."""
    from twin.design.problem import design_problem
    from twin.scenario import Scenario

    s = Scenario()
    out: dict[str, np.ndarray] = {}
    problems = {"friction": design_problem(s, "hinf"), "rigid": design_problem(s, "hinf_backlash")}
    for kind, p in problems.items():
        names = {"vertices": p.vertex_names, "grid": p.grid_names}
        for key in SETS:
            models = getattr(p, key)
            if models is None:
                continue
            for f in FIELDS:
                out[f"{kind}/{key}/{f}"] = np.stack([getattr(m, f) for m in models])
            if key in names:
                out[f"{kind}/{key}/names"] = np.array(names[key])
    loop = problems["rigid"].loop
    from twin.design.bristle import bristle_curves as curves

    if loop.velocity is not VelocitySource.ESTIMATED or loop.bristle_friction != curves(s.plant) \
            or [op.name for op in loop.operating_points] != ["rest"]:
        raise ValueError("the paper scenario's loop is no longer the one loop_law assumes")
    for key, plants in (("rest", loop.plants["rest"]), ("friction_free", loop.friction_free)):
        out[f"loop/{key}/A"] = np.stack([q.A for q in plants])
        out[f"loop/{key}/B"] = np.stack([q.B for q in plants])
    out["loop/names/names"] = np.array([q.name for q in loop.plants["rest"]])
    rigid = problems["rigid"]
    for key in ("sample_time", "torque_limit", "reference", "encoder_resolution"):
        out[key] = np.array(getattr(rigid, key))
    out["min_decay_rate"] = np.array(loop.min_decay_rate)
    out[BRISTLE_POLES] = np.array(problems["friction"].bristle_poles)
    out["bristle_curves"] = np.array([[getattr(c, f) for f in CURVE_FIELDS] for c in curves(s.plant)])
    return out


def write(path: Path = FILE) -> None:
    """Rewrite the file from the design pass."""
    np.savez_compressed(path, **arrays())


if __name__ == "__main__":
    write()
