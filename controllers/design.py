"""A named design of the registry, its result object, and the paper's LMI loop.

Size: the Design result with its controllers.json record, and the LMI loop the paper's
three designs come from (synthesize, check the step's torque, re-weight, certify).
:func:`design` asks the registry (:mod:`controllers.registry`) for the named
controller and runs its synthesis; the PID baseline has its own
(:mod:`controllers.pid`).

- ``hinf``: the proposed design. Polytopic H-infinity state feedback on the
  six-state model with the linearized friction states, ``w = [d_alpha, r]``.
- ``hinf_backlash``: the same on the four-state model (backlash only, no
  friction states).
- ``robust_lq``: guaranteed-cost LQ on the four-state model; backlash and
  friction ignored.

Each takes the design-model vertices (and an interior grid of the inertia box
for the certificate) as plain matrices, synthesizes (:mod:`controllers.hinf`,
:mod:`controllers.robust_lq`), certifies (:mod:`controllers.certificate`) and
returns a frozen :class:`Design`. A design whose certificate fails is not
returned: :class:`~controllers.errors.DesignError` says which check failed.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from controllers.augmentation import (DesignModel, PerformanceOutput, ServoModel, performance_output,
                                      servo_model, servo_state_names)
from controllers.certificate import Certificate, certify, step_response
from controllers.errors import DesignError, SpecError
from controllers.hinf import synthesize_hinf
from controllers.lmi import SolverReport
from controllers.loop_certificate import LoopCertificate
from controllers.refined import SynthesisRecord, apply_options
from controllers.robust_lq import synthesize_robust_lq
from controllers.runtime import FRICTION_NAMES, RIGID_NAMES, BristleCurve, RuntimeController, VelocitySource
from controllers.registry import controller_kind, controller_names
from controllers.spec import DesignSpec, HinfSpec, LQSpec

MAX_INPUT_WEIGHT_STEPS = 8  # re-solves allowed to bring the step's torque under the margin


def _response_time_step(m: ServoModel, K: np.ndarray, sample_time: float) -> float:
    """Step of the certificate's step response: the sample time, finer for fast poles."""
    fastest = float(np.abs(np.linalg.eigvals(m.A + m.B2 @ K)).max())
    return min(sample_time, 0.1 / max(fastest, 1e-9))


@dataclass(frozen=True, eq=False)
class Design:
    """A certified controller ``u = K x_e`` and everything it was designed on.

    Attributes
    ----------
    name
        The registered controller's name (:mod:`controllers.registry`).
    state_names
        Names of ``x_e``: the plant states then ``int_e``.
    K
        Gains, shape ``(n,)``, in the order of ``state_names`` (N m per unit state).
    sample_time
        Period the runtime controller and the certificate use, s.
    bound_name
        ``"gamma"`` (H-infinity) or ``"cost_bound"`` (LQ).
    gamma, cost_bound
        The certified objective (the other is ``None``).
    solver
        Clarabel's report of the accepted solve (``None``: no solve, a tuning rule).
    lmi_residual
        Largest equilibrated eigenvalue of the unscaled LMIs at the solution (< 0; ``None`` without LMIs).
    synthesis_time
        Wall time of the synthesis (scaling, LMI solve, residual check), s.
    certificate
        The independent certificate (``certificate.ok`` is true unless the
        design was asked for with ``strict=False``; ``None`` for a search's
        uncertified gain, ``certified=False``).
    vertices
        The servo-augmented design-model vertices ``A_e, B1e, B2e``.
    output
        ``C2, D2`` of the performance output.
    bristle_poles
        ``(a_d, a_l)`` of the eq. 22 filter (friction designs), else ``None``.
    velocity_filter_time_constant
        Low-pass on estimated velocities the certificate used, s.
    spec
        The design's own specification, with the ``W_u`` actually used.
    W_u_requested
        ``W_u`` as specified, before the input bound raised it
        (:attr:`~controllers.spec.DesignSpec.torque_margin`).
    torque_limit, reference
        The limit and the step the certificate checked, N m and rad.
    lyapunov_condition
        ``cond(X)`` of the accepted LMI solution equilibrated to a unit
        diagonal (independent of units and of the solver's coordinates;
        ``K = Y X^-1``: a large value means an ill-conditioned gain
        extraction, as on the LMI boundary).
    loop_certificate
        The certificate of the loop that runs
        (:mod:`controllers.loop_certificate`), when the caller computed it.
    synthesis_record
        What the synthesis options (``lyapunov``, ``refine``) did: the LMI
        gain's and the final gain's bound and true worst case on the vertices
        and the dense grid (:class:`~controllers.refined.SynthesisRecord`);
        ``None`` without a dense grid.
    """

    name: str
    state_names: tuple[str, ...]
    K: np.ndarray
    sample_time: float
    bound_name: str
    gamma: float | None
    cost_bound: float | None
    solver: SolverReport | None
    lmi_residual: float | None
    synthesis_time: float
    certificate: Certificate
    vertices: tuple[ServoModel, ...]
    output: PerformanceOutput
    bristle_poles: tuple[float, float] | None
    velocity_filter_time_constant: float
    spec: object  # the kind's specification (HinfSpec, LQSpec, PIDSpec, ...)
    W_u_requested: float
    torque_limit: float
    reference: float
    lyapunov_condition: float | None = None
    loop_certificate: LoopCertificate | None = None
    synthesis_record: SynthesisRecord | None = None

    @property
    def bound(self) -> float:
        """``gamma`` or ``cost_bound``, whichever this design certifies."""
        return self.gamma if self.bound_name == "gamma" else self.cost_bound

    @property
    def certified(self) -> bool:
        """Every certificate holds: the design model's and the loop's (friction removed included).

        A certificate that was not computed (``None``) does not hold.
        """
        return (self.certificate is not None and self.certificate.ok
                and self.loop_certificate is not None and self.loop_certificate.ok)

    def runtime_controller(self, *, torque_limit: float | None,
                           velocity: VelocitySource | str = VelocitySource.ESTIMATED,
                           sample_time: float | None = None,
                           velocity_filter_time_constant: float | None = None,
                           anti_windup: bool = True,
                           bristle_friction: Sequence[BristleCurve] | None = None) -> RuntimeController:
        """A fresh :class:`~controllers.runtime.RuntimeController` running this design.

        ``torque_limit=None`` runs unsaturated; ``sample_time`` defaults to the
        design's (pass the physics step for a controller updated every step);
        ``bristle_friction`` (friction designs) selects the LuGre bristle observer.
        """
        return RuntimeController(
            K=self.K, state_names=self.state_names,
            sample_time=self.sample_time if sample_time is None else sample_time,
            bristle_poles=self.bristle_poles, torque_limit=torque_limit, velocity=velocity,
            velocity_filter_time_constant=(self.velocity_filter_time_constant
                                           if velocity_filter_time_constant is None
                                           else velocity_filter_time_constant),
            anti_windup=anti_windup,
            bristle_friction=bristle_friction if self.bristle_poles is not None else None)

    def to_dict(self) -> dict:
        """JSON-ready: the ``controllers.json`` entry of this design.

        Wall times are left out so that the same scenario writes the same file.
        """
        C2, D2 = self.output.C2.tolist(), self.output.D2.tolist()
        return {
            "name": self.name,
            "state_names": list(self.state_names),
            "K": [[float(k) for k in self.K]],  # 1 x n: u = K x_e
            "sample_time": self.sample_time,
            "objective": self.bound_name,
            "gamma": self.gamma,
            "cost_bound": self.cost_bound,
            "solver_status": "not run (a tuning rule)" if self.solver is None else self.solver.status,
            "solver": None if self.solver is None else self.solver.to_dict(),
            "lmi_residual": self.lmi_residual,
            "torque_limit": self.torque_limit,
            "reference": self.reference,
            "bristle_poles": None if self.bristle_poles is None else list(self.bristle_poles),
            "velocity_filter_time_constant": self.velocity_filter_time_constant,
            "spec": asdict(self.spec),
            "W_u_requested": self.W_u_requested,
            "certified": self.certified,
            "certificate": self.certificate.to_dict(),
            "lyapunov_condition": self.lyapunov_condition,
            "loop_certificate": None if self.loop_certificate is None else self.loop_certificate.to_dict(),
            "synthesis": None if self.synthesis_record is None else self.synthesis_record.to_dict(),
            "vertices": [{"name": p.name, "A": m.A.tolist(), "B1": m.B1.tolist(), "B2": m.B2.tolist(),
                          "C2": C2, "D2": D2}
                         for p, m in zip(self.certificate.vertices, self.vertices)],
        }


def runtime_controller_from_dict(entry: dict, *, torque_limit: float | None,
                                 velocity: VelocitySource | str = VelocitySource.ESTIMATED,
                                 sample_time: float | None = None,
                                 anti_windup: bool = True,
                                 bristle_friction: Sequence[BristleCurve] | None = None) -> RuntimeController:
    """A :class:`~controllers.runtime.RuntimeController` from a ``controllers.json`` entry."""
    try:
        return RuntimeController(
            K=entry["K"], state_names=entry["state_names"],
            sample_time=entry["sample_time"] if sample_time is None else sample_time,
            bristle_poles=entry.get("bristle_poles"), torque_limit=torque_limit, velocity=velocity,
            velocity_filter_time_constant=entry.get("velocity_filter_time_constant", 0.0),
            anti_windup=anti_windup,
            bristle_friction=bristle_friction if entry.get("bristle_poles") is not None else None)
    except (KeyError, TypeError) as err:
        raise SpecError("controllers.json entry", str(err), "K, state_names, sample_time") from None


def _check_models(name: str, models: Sequence[DesignModel], n: int, what: str) -> None:
    for i, m in enumerate(models):
        if not isinstance(m, DesignModel):
            raise SpecError(f"{what}[{i}]", type(m).__name__, "a controllers.augmentation.DesignModel")
        if m.n_states != n:
            raise SpecError(f"{what}[{i}].A", m.A.shape, f"{n} states for design {name!r}")


def _check_number(name: str, value, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(name, value, "a finite number")
    if positive and value <= 0:
        raise SpecError(name, value, "a finite number > 0")
    return float(value)


def checked_problem(name: str, n_states: int, *, vertices, grid, dense_grid=(), sample_time, torque_limit,
                    reference, encoder_resolution) -> tuple[float, float, float, float]:
    """The design problem's models (``n_states`` each) and numbers checked:
    ``(sample_time, limit, reference, resolution)``."""
    if not vertices:
        raise SpecError("vertices", vertices, "at least one design-model vertex")
    for what, models in (("vertices", vertices), ("grid", grid), ("dense_grid", dense_grid)):
        _check_models(name, models, n_states, what)
    r = _check_number("reference", reference, positive=False)
    if r == 0:
        raise SpecError("reference", reference, "a non-zero step in rad")
    return (_check_number("sample_time", sample_time), _check_number("torque_limit", torque_limit), r,
            _check_number("encoder_resolution", encoder_resolution))


def _synthesize(*, name: str, spec: HinfSpec | LQSpec, design_spec: DesignSpec,
                vertices: Sequence[ServoModel], state_names: Sequence[str], sample_time: float):
    """One synthesis of ``spec``: ``(output, solution)``."""
    output = performance_output(W_x=spec.W_x, W_e=spec.W_e, W_u=spec.W_u)
    common = dict(vertices=vertices, output=output, state_names=state_names, region=spec.region,
                  sample_time=sample_time, margin=design_spec.lmi_margin,
                  tolerance=design_spec.solver_tolerance, design=name, backoff=design_spec.backoff)
    if isinstance(spec, LQSpec):
        return output, synthesize_robust_lq(initial_covariance=spec.initial_covariance, **common)
    return output, synthesize_hinf(fed_back=fed_back_states(state_names, spec), **common)


def fed_back_states(state_names: Sequence[str], spec: HinfSpec) -> tuple[bool, ...] | None:
    """Per state of ``x_e``, whether ``spec``'s law feeds it back; ``None``: all (the full-state law).

    ``spec.bristle_feedback = False`` leaves out the bristle estimates ``z_d, z_l``.
    """
    if spec.bristle_feedback or not set(FRICTION_NAMES) & set(state_names):
        return None
    return tuple(n not in FRICTION_NAMES for n in state_names)


def friction_free_vertex(model: DesignModel, bristle_poles: Sequence[float]) -> DesignModel:
    """The six-state design model with the friction force removed, from the four-state ``model``.

    The discs see no friction (``model``'s rows: belt, viscous ``c_d, c_l``);
    the bristle rows ``z' = omega - a z`` (poles ``bristle_poles``) are kept,
    so the state is that of the friction model: at ``friction scale 0`` of
    :attr:`~controllers.spec.HinfSpec.friction_free_vertices`.
    """
    A = np.zeros((6, 6))
    A[:4, :4] = model.A
    for row, col, a in ((2, 4, bristle_poles[0]), (3, 5, bristle_poles[1])):
        A[col, row] = 1.0
        A[col, col] = -a
    pad = np.zeros((2, 1))
    return DesignModel(A=A, B1=np.vstack([model.B1, pad]), B2=np.vstack([model.B2, pad]),
                       C=np.hstack([model.C, np.zeros((1, 2))]))


def _synthesize_within_torque(*, name: str, spec: HinfSpec | LQSpec, design_spec: DesignSpec,
                              vertices: Sequence[ServoModel], state_names: Sequence[str],
                              sample_time: float, target: float, reference: float):
    """The input bound: raise ``W_u`` until the unsaturated step needs at most ``target`` N m.

    Secant steps in ``log(peak)`` against ``log(W_u)`` (first slope -2/3),
    aiming 2 % inside the target; at most :data:`MAX_INPUT_WEIGHT_STEPS`
    re-solves, and only while the peak keeps falling. Returns ``(spec,
    output, solution)`` of the solve with the smallest peak (``target = 0``:
    the first solve, unchecked).
    """
    kw = dict(name=name, design_spec=design_spec, vertices=vertices, state_names=state_names,
              sample_time=sample_time)
    output, sol = _synthesize(spec=spec, **kw)
    if target == 0:
        return spec, output, sol
    best, last = None, None  # (peak, spec, output, solution); (peak, W_u) of the previous solve
    for step in range(MAX_INPUT_WEIGHT_STEPS + 1):
        if step:
            output, sol = _synthesize(spec=spec, **kw)
        peak = max(step_response(m, sol.K, reference=reference,
                                 time_step=_response_time_step(m, sol.K, sample_time)).peak_torque for m in vertices)
        improved = best is None or peak < best[0]
        if improved:
            best = (peak, spec, output, sol)
        if peak <= target or not improved:
            break  # fits, or raising W_u no longer helps
        slope = -2.0 / 3.0 if last is None else math.log(peak / last[0]) / math.log(spec.W_u / last[1])
        last = (peak, spec.W_u)
        spec = dataclasses.replace(spec, W_u=spec.W_u * math.exp(math.log(0.98 * target / peak)
                                                                 / min(slope, -0.05)))
    return best[1], best[2], best[3]


def lmi_design(*, name: str, spec: HinfSpec | LQSpec, design_spec: DesignSpec, friction: bool,
            vertices: Sequence[DesignModel], grid: Sequence[DesignModel], sample_time: float,
            torque_limit: float, reference: float, encoder_resolution: float,
            bristle_poles: Sequence[float] | None, vertex_names: Sequence[str] | None,
            grid_names: Sequence[str] | None,
            friction_free: Sequence[DesignModel] | None = None, strict: bool = True,
            certified: bool = True, dense_grid: Sequence[DesignModel] = ()) -> Design:
    names = (*RIGID_NAMES, *FRICTION_NAMES) if friction else RIGID_NAMES
    sample_time, limit, r, resolution = checked_problem(name, len(names), vertices=vertices, grid=grid,
                                                        dense_grid=dense_grid, sample_time=sample_time,
                                                        torque_limit=torque_limit, reference=reference,
                                                        encoder_resolution=encoder_resolution)
    poles = None
    if friction:
        if bristle_poles is None or len(tuple(bristle_poles)) != 2:
            raise SpecError("bristle_poles", bristle_poles, "(a_d, a_l) in 1/s for the friction states")
        poles = tuple(_check_number(f"bristle_poles[{i}]", a) for i, a in enumerate(bristle_poles))
        for i, m in enumerate(list(vertices) + list(grid)):
            model_poles = (-m.A[4, 4], -m.A[5, 5])
            if not np.allclose(model_poles, poles, rtol=1e-9, atol=0.0):
                raise SpecError("bristle_poles", poles, f"the design model's z' = omega - a z poles "
                                                        f"{model_poles} (model {i})")
    x_names = servo_state_names(names)
    vertex_names = list(vertex_names or (f"vertex{i + 1}" for i in range(len(vertices))))
    if friction and spec.friction_free_vertices:
        if friction_free is None or len(friction_free) != len(vertices):
            raise SpecError("friction_free", friction_free,
                            f"the {len(vertices)} four-state models at the vertices (friction_free_vertices)")
        _check_models(name, friction_free, len(RIGID_NAMES), "friction_free")
        vertices = [*vertices, *(friction_free_vertex(m, poles) for m in friction_free)]
        vertex_names = [*vertex_names, *(f"{v}_friction_free" for v in vertex_names)]
    servo = tuple(servo_model(m) for m in vertices)
    servo_grid = tuple(servo_model(m) for m in grid)
    W_u_asked = spec.W_u
    t0 = time.perf_counter()
    spec, output, sol = _synthesize_within_torque(
        name=name, spec=spec, design_spec=design_spec, vertices=servo, state_names=x_names,
        sample_time=sample_time, target=design_spec.torque_margin * limit, reference=r)
    if isinstance(spec, LQSpec):
        bound_name, gamma, cost = "cost_bound", None, sol.cost_bound
    else:
        bound_name, gamma, cost = "gamma", sol.gamma, None
    synthesis_time = time.perf_counter() - t0  # the LMI synthesis alone (with the input bound's re-solves)
    K, record = sol.K, None
    if dense_grid and (certified or spec.refine or spec.lyapunov != "common"):
        K, bound, record = apply_options(
            spec=spec, vertices=servo, dense=[servo_model(m) for m in dense_grid], output=output, K=sol.K,
            bound=gamma if cost is None else cost, scaling=sol.scaling, sample_time=sample_time,
            fed_back=None if isinstance(spec, LQSpec) else fed_back_states(x_names, spec),
            margin=design_spec.lmi_margin, tolerance=design_spec.solver_tolerance, design=name,
            certified=certified, max_boxes=design_spec.partition_boxes)
        gamma, cost = (None, bound) if isinstance(spec, LQSpec) else (bound, None)
    elif spec.refine or spec.lyapunov != "common":
        raise SpecError("dense_grid", (), f"the grid of the true worst case for {name}'s synthesis options")
    K = np.array(np.atleast_2d(K)[0], dtype=float)
    K.setflags(write=False)
    d = 1.0 / np.sqrt(np.diag(sol.X))
    lyapunov_condition = float(np.linalg.cond(d[:, None] * sol.X * d[None, :]))  # X at unit diagonal
    designed = functools.partial(
        Design, name=name, state_names=x_names, K=K, sample_time=sample_time, bound_name=bound_name, gamma=gamma,
        cost_bound=cost, solver=sol.report, lmi_residual=sol.residual, synthesis_time=synthesis_time,
        vertices=servo, output=output, bristle_poles=poles,
        velocity_filter_time_constant=design_spec.velocity_filter_time_constant, spec=spec,
        W_u_requested=W_u_asked, torque_limit=limit, reference=r, lyapunov_condition=lyapunov_condition,
        synthesis_record=record)
    if not certified:  # a gain for a search, never returned to a user
        return designed(certificate=None)
    cert = certify(K=K, state_names=x_names, vertices=servo, grid=servo_grid, output=output,
                   bound_name=bound_name, bound=gamma if cost is None else cost, region=spec.region,
                   sample_time=sample_time, torque_limit=limit, reference=r, encoder_resolution=resolution,
                   bristle_poles=poles,
                   velocity_filter_time_constant=design_spec.velocity_filter_time_constant,
                   initial_covariance=getattr(spec, "initial_covariance", None),
                   vertex_names=vertex_names, grid_names=grid_names,
                   friction_free=None if friction_free is None else
                   [servo_model(m) for m in friction_free],
                   torque_check=design_spec.linear_torque_check)
    if strict and not cert.ok:
        raised = (f" (W_u raised from {W_u_asked:.4g} to {spec.W_u:.4g} by the input bound)"
                  if spec.W_u != W_u_asked else "")
        shown = list(cert.failures[:3]) + ([f"{len(cert.failures) - 3} more"] if len(cert.failures) > 3 else [])
        raise DesignError(name, "the certificate failed: " + "; ".join(shown) + raised)
    return designed(certificate=cert)


def design(name: str, *, vertices: Sequence[DesignModel], grid: Sequence[DesignModel] = (),
           spec: DesignSpec | None = None, sample_time: float, torque_limit: float, reference: float,
           encoder_resolution: float, bristle_poles: Sequence[float] | None = None,
           vertex_names: Sequence[str] | None = None, grid_names: Sequence[str] | None = None,
           friction_free: Sequence[DesignModel] | None = None, strict: bool = True,
           certified: bool = True, dense_grid: Sequence[DesignModel] = ()) -> Design:
    """Synthesize and certify the named design (a controller of :mod:`controllers.registry`).

    Parameters
    ----------
    name
        A registered controller: ``hinf`` (six-state models with friction
        states, ``bristle_poles`` required), ``hinf_backlash``, ``robust_lq``,
        ``pid`` (four-state models), or one registered at run time.
    vertices
        Design-model vertices ``(A, B1, B2, C)`` (eq. 31 order).
    grid
        Interior points of the inertia box for the certificate.
    spec
        The specification (:class:`~controllers.spec.DesignSpec`, defaults if ``None``).
    sample_time
        Controller period, s.
    torque_limit
        Motor limit the unsaturated reference step must respect, N m.
    reference
        The reference step, rad.
    encoder_resolution
        One encoder count, rad (for the quantization bound).
    bristle_poles
        ``(a_d, a_l)``, 1/s, of the friction states (checked against the models).
    vertex_names, grid_names
        Labels of the points in the certificate.
    friction_free
        For ``hinf``: the four-state models (no friction) at the vertices; the
        certificate then reports, for information, whether the runtime loop is
        stable without the friction the design compensates. Required with
        ``hinf.friction_free_vertices``: the synthesis polytope then adds, at
        each vertex, the six-state model with the friction force removed
        (:func:`friction_free_vertex`), certified as ``<vertex>_friction_free``.
    strict
        ``True``: a design whose certificate fails raises :class:`DesignError`;
        ``False``: it is returned with its failed certificate (``certificate.ok``
        false), for studies that show uncertifiable points as such.
    certified
        ``False``: synthesis only, ``certificate`` is ``None`` (the gains of a
        search, e.g. the effort matching's root search, which certifies only
        its result).
    dense_grid
        Points of the inertia box (the loop certificate's dense grid) on
        which, with the vertices, the true worst case of the objective is
        taken: required by the synthesis options ``lyapunov = "vertex"`` and
        ``refine`` (:mod:`controllers.refined`); given, the design records its
        tightness (:attr:`Design.synthesis_record`).

    Raises
    ------
    SpecError
        Bad input (shapes, numbers, names).
    DesignError
        Infeasible, numerically failed, or not certified.
    """
    spec = DesignSpec() if spec is None else spec
    if name not in controller_names():
        raise SpecError("design", name, "one of " + ", ".join(controller_names()))
    kind = controller_kind(name)
    friction = kind.friction_states
    return kind.synthesize(kind, spec.spec_of(name), spec,
                           vertices=vertices, grid=grid, sample_time=sample_time, torque_limit=torque_limit,
                           reference=reference, encoder_resolution=encoder_resolution,
                           bristle_poles=bristle_poles if friction else None,
                           vertex_names=vertex_names, grid_names=grid_names,
                           friction_free=friction_free if friction else None, strict=strict,
                           certified=certified, dense_grid=dense_grid)
