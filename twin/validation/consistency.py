"""Consistency: the twin with every extra effect off is the reduced linear model.

Two checks, each against its threshold (:class:`~twin.scenario.validation_settings.Thresholds`):

**Linearization** (:func:`linearization_residual`, per inertia case). The
twin built with :meth:`Effects.none() <twin.scenario.Effects.none>` is
differentiated by ``mujoco.mjd_transitionFD`` at rest: its one-step map
``x+ = A_d x + B_d u`` on ``[theta_d, theta_l, omega_d, omega_l]``. The
continuous model it implies is read off the matrix logarithm of the
zero-order-hold block ``[[A_d, B_d], [0, 1]] = expm([[A, B2], [0, 0]] h)``
and compared with the analytic :func:`twin.reduced.model.design_model`
(``friction_states=False``) by relative Frobenius norm, for ``A`` and
``B2``; the belt mode's frequency is compared too. What remains is the
integrator's own error (``implicitfast`` is first order: ~5e-4 at 1e-4 s),
where ``(A_d - I)/h`` would add the discretization's ``A^2 h/2`` (1e-3).

**Closed loop** (:func:`closed_loop_pair`, per controller and case). The same
controller, with the ideal loop of ``Effects.none()`` (controller at every
physics step, exact velocities, no saturation), drives the consistent twin
and the reduced model with ``ReducedOptions(dead_zone=False, lugre="off")``,
both through :func:`twin.engine.scalar.run_closed_loop`; their load angles
must agree within ``consistency_mismatch_rad``. A controller that does not
stabilize the reduced model (its run diverges) cannot compare the two plants:
when both runs diverge the pair is reported *not comparable* and left out;
when only one does, the check fails.

The reduced model in both checks has ``K_L`` times
``validation.reduced_K_L_scale`` (1: the consistent pair).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from scipy.linalg import logm

from controllers.design import Design
from twin.plant.builder import build_twin
from twin.plant.physics import twin_ids
from twin.reduced.model import design_model
from twin.engine.scalar import run_closed_loop
from twin.errors import RunDiverged
from twin.scenario import Effects, LuGreMode, ReducedOptions, Scenario
from twin.scenario.parameters import InertiaCase
from twin.engine.reduced_batch import reduced_plant
from twin.runs.mismatch import load_angle_difference

#: The reduced model of the consistent pair: no dead zone, no LuGre.
CONSISTENT_REDUCED = ReducedOptions(dead_zone=False, lugre=LuGreMode.OFF)
FD_EPSILON = 1e-6  # finite-difference step of mjd_transitionFD


@dataclass(frozen=True)
class LinearizationResidual:
    """The twin's linearization against the analytic reduced model at one case."""

    case: str
    A_rel_error: float  # ||A_twin - A|| / ||A||
    B_rel_error: float  # ||B_twin - B2|| / ||B2||
    belt_mode_rel_error: float  # |omega_twin - omega_n| / omega_n of the belt mode

    @property
    def worst(self) -> float:
        return max(self.A_rel_error, self.B_rel_error, self.belt_mode_rel_error)

    def to_dict(self) -> dict:
        return {"case": self.case, "A_rel_error": self.A_rel_error, "B_rel_error": self.B_rel_error,
                "belt_mode_rel_error": self.belt_mode_rel_error}


def twin_transition(scenario: Scenario, case: InertiaCase) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of the consistent twin at rest, in the order ``[theta_d, theta_l, omega_d, omega_l]``."""
    m = build_twin(plant=scenario.plant, case=case, effects=Effects.none(), physics_timestep=scenario.physics_timestep,
                   integrator=scenario.physics_integrator, scene=False).model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    nx = 2 * m.nv + m.na
    A_d, B_d = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, d, FD_EPSILON, True, A_d, B_d, None, None)
    ids = twin_ids(m)
    order = [ids.qvel_drive, ids.qvel_load, m.nv + ids.qvel_drive, m.nv + ids.qvel_load]
    return A_d[np.ix_(order, order)], B_d[order][:, [ids.ctrl_motor]]


def _belt_mode(A: np.ndarray) -> float:
    ev = np.linalg.eigvals(A)
    return float(abs(ev[np.argmax(np.abs(ev.imag))]))


def linearization_residual(scenario: Scenario, case: InertiaCase) -> LinearizationResidual:
    """The twin's continuous model (from ``mjd_transitionFD``) against ``design_model`` at ``case``."""
    h = scenario.physics_timestep
    A_d, B_d = twin_transition(scenario, case)
    G = np.eye(5)
    G[:4, :4], G[:4, 4:] = A_d, B_d
    L = np.real(logm(G)) / h
    A_twin, B_twin = L[:4, :4], L[:4, 4:]
    ref = design_model(reduced_plant(scenario.plant, scenario.validation.reduced_K_L_scale),
                       case.J_d_star, case.J_l, friction_states=False)
    mode, mode_ref = _belt_mode(A_twin), _belt_mode(np.asarray(ref.A))
    return LinearizationResidual(
        case=case.name,
        A_rel_error=float(np.linalg.norm(A_twin - ref.A) / np.linalg.norm(ref.A)),
        B_rel_error=float(np.linalg.norm(B_twin - ref.B2) / np.linalg.norm(ref.B2)),
        belt_mode_rel_error=abs(mode - mode_ref) / mode_ref,
    )


class PairStatus(enum.StrEnum):
    """How a closed-loop consistency pair came out."""

    COMPARED = "compared"  # both ran to the end: the mismatch is measured
    NOT_COMPARABLE = "not_comparable"  # both diverged: the controller does not stabilize the pair
    ONE_DIVERGED = "one_diverged"  # only one plant diverged: inconsistent


@dataclass(frozen=True)
class PairResidual:
    """The closed-loop mismatch of the consistent pair for one controller and case."""

    controller: str
    case: str
    status: PairStatus
    max_mismatch_rad: float | None  # max |theta_l twin - reduced| (COMPARED only)
    rms_mismatch_rad: float | None
    twin_failure: str | None  # RunDiverged text, if any
    reduced_failure: str | None

    def to_dict(self) -> dict:
        return {"controller": self.controller, "case": self.case, "status": self.status.value,
                "max_mismatch_rad": self.max_mismatch_rad, "rms_mismatch_rad": self.rms_mismatch_rad,
                "twin_failure": self.twin_failure, "reduced_failure": self.reduced_failure}

    @classmethod
    def from_dict(cls, d: dict) -> "PairResidual":
        return cls(controller=d["controller"], case=d["case"], status=PairStatus(d["status"]),
                   # the keys' old names (``max_gap_rad``, ``rms_gap_rad``) in checkpoints written before the rename
                   max_mismatch_rad=d.get("max_mismatch_rad", d.get("max_gap_rad")),
                   rms_mismatch_rad=d.get("rms_mismatch_rad", d.get("rms_gap_rad")),
                   twin_failure=d["twin_failure"], reduced_failure=d["reduced_failure"])


def consistent_reduced_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with the consistent reduced model (and its ``K_L`` scaled)."""
    return replace(scenario, reduced=CONSISTENT_REDUCED,
                   plant=reduced_plant(scenario.plant, scenario.validation.reduced_K_L_scale))


def closed_loop_pair(*, scenario: Scenario, design: Design, case: InertiaCase) -> PairResidual:
    """Run ``design`` on the consistent twin and on the consistent reduced model; their mismatch."""
    none = Effects.none()
    runs, failures = [], []
    for plant_kind, sc in (("twin", scenario), ("reduced", consistent_reduced_scenario(scenario))):
        try:
            runs.append(run_closed_loop(scenario=sc, design=design, plant_kind=plant_kind, case=case, effects=none))
            failures.append(None)
        except RunDiverged as err:
            runs.append(None)
            failures.append(str(err))
    twin, reduced = runs
    if twin is None and reduced is None:
        status, gmax, grms = PairStatus.NOT_COMPARABLE, None, None
    elif twin is None or reduced is None:
        status, gmax, grms = PairStatus.ONE_DIVERGED, None, None
    else:
        g = load_angle_difference(twin, reduced)
        status, gmax, grms = PairStatus.COMPARED, float(np.max(np.abs(g))), float(np.sqrt(np.mean(g * g)))
    return PairResidual(controller=design.name, case=case.name, status=status, max_mismatch_rad=gmax,
                        rms_mismatch_rad=grms, twin_failure=failures[0], reduced_failure=failures[1])


@dataclass(frozen=True)
class ConsistencyResult:
    """Both checks and the verdict."""

    linearization: tuple[LinearizationResidual, ...]
    closed_loop: tuple[PairResidual, ...]
    linearization_tolerance: float
    mismatch_tolerance: float

    @property
    def linearization_worst(self) -> float:
        return max(r.worst for r in self.linearization)

    @property
    def worst_mismatch(self) -> float | None:
        """Largest mismatch over the compared pairs (``None``: none compared)."""
        mismatches = [p.max_mismatch_rad for p in self.closed_loop if p.status is PairStatus.COMPARED]
        return max(mismatches) if mismatches else None

    @property
    def problems(self) -> tuple[str, ...]:
        """Why the check fails; empty when it passes."""
        out = []
        for r in self.linearization:
            if r.worst > self.linearization_tolerance:
                out.append(f"linearization at {r.case}: relative error {r.worst:.3g} > "
                           f"{self.linearization_tolerance:g}")
        for p in self.closed_loop:
            if p.status is PairStatus.ONE_DIVERGED:
                out.append(f"closed loop {p.controller} at {p.case}: only one plant diverged "
                           f"({p.twin_failure or p.reduced_failure})")
            elif p.status is PairStatus.COMPARED and p.max_mismatch_rad > self.mismatch_tolerance:
                out.append(f"closed loop {p.controller} at {p.case}: max mismatch {p.max_mismatch_rad:.3g} rad > "
                           f"{self.mismatch_tolerance:g} rad")
        if self.closed_loop and self.worst_mismatch is None and not any(
                p.status is PairStatus.ONE_DIVERGED for p in self.closed_loop):
            out.append("closed loop: no controller stabilizes the consistent pair, nothing was compared")
        return tuple(out)

    @property
    def passed(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        return {
            "passed": self.passed,
            "problems": list(self.problems),
            "linearization_tolerance": self.linearization_tolerance,
            "mismatch_tolerance_rad": self.mismatch_tolerance,
            "linearization_worst": self.linearization_worst,
            "worst_mismatch_rad": self.worst_mismatch,
            "linearization": [r.to_dict() for r in self.linearization],
            "closed_loop": [p.to_dict() for p in self.closed_loop],
        }
