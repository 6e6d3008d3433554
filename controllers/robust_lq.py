"""Guaranteed-cost LQ over the polytope with one common Lyapunov matrix.

Cost ``J = integral(z'z) dt``, ``z = C2 x_e + D2 u`` (so ``Q = C2'C2``,
``R = D2'D2``). If for every vertex ``i``, with ``X > 0`` and ``Y = K X``::

    [[A_i X + X A_i' + B2_i Y + Y' B2_i',  (C2 X + D2 Y)'],
     [C2 X + D2 Y,                        -I            ]]  < 0

then ``P = X^-1`` satisfies ``A_cl' P + P A_cl + Q + K'RK < 0`` at every point
of the polytope, and ``J(x0) <= x0' P x0``. For initial states of covariance
``Sigma0``, ``E[J] <= trace(F' X^-1 F) <= trace(Z)`` with ``Sigma0 = F F'`` and
``[[Z, F'], [F, X]] > 0``; ``trace(Z)`` is minimized. On one
vertex the minimum is ``trace(Sigma0^1/2 P_ARE Sigma0^1/2)`` and ``K`` the LQR.

Backlash and friction are ignored: only ``A`` and ``B2`` of the four-state
model enter (the reference and ``d_alpha`` columns of ``B1e`` do not).

References
----------
S. S. L. Chang, T. K. C. Peng, "Adaptive guaranteed cost control of systems
with uncertain parameters", IEEE TAC 17(4), 1972. S. Boyd et al., "Linear
Matrix Inequalities in System and Control Theory", SIAM 1994, section 7.2.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import math

import numpy as np

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.errors import DesignError, SpecError
from controllers.lmi import (Decision, SolverReport, block, failure, max_equilibrated_eigenvalue, solve_checked,
                             solve_lmis, sym, trace)
from controllers.region import region_lmis
from controllers.riccati import lqr
from controllers.scaling import Scaling, physical_scaling, time_scale
from controllers.spec import PoleRegion


@dataclass(frozen=True, eq=False)
class LQSolution:
    """The result of :func:`synthesize_robust_lq`, unscaled.

    Attributes
    ----------
    K
        ``u = K x_e``.
    cost_bound
        ``trace(Z)``: bound on ``E[J]`` for initial covariance ``Sigma0`` at
        every point of the polytope.
    X, Y, Z
        The LMI solution in physical units.
    report, residual, scaling
        As for :class:`~controllers.hinf.HinfSolution`.
    """

    K: np.ndarray
    cost_bound: float
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    report: SolverReport
    residual: float
    scaling: Scaling


def guaranteed_cost_lmi(m: ServoModel, output: PerformanceOutput, X, Y):
    """The guaranteed-cost LMI ``F < 0`` of one vertex (arrays or :class:`~controllers.lmi.Affine`)."""
    M = m.A @ X + m.B2 @ Y
    CX = output.C2 @ X + output.D2 @ Y
    nz = output.C2.shape[0]
    return block([[sym(M) * 2.0, CX.T], [CX, -np.eye(nz)]])


def synthesize_robust_lq(*, vertices: Sequence[ServoModel], output: PerformanceOutput,
                         initial_covariance: Sequence[float], state_names: Sequence[str],
                         region: PoleRegion, sample_time: float, margin: float, tolerance: float,
                         design: str = "robust_lq", backoff: float = 0.0) -> LQSolution:
    """Minimize the guaranteed cost ``trace(Z)`` over the polytope.

    Parameters are those of :func:`~controllers.hinf.synthesize_hinf`, plus
    ``initial_covariance``: the diagonal of ``Sigma0`` (one entry per state of ``x_e``),
    and ``backoff``: with ``backoff > 0`` the gain is extracted off the LMI
    boundary, at the cost bound fixed ``backoff`` above the optimum, solved as
    a feasibility problem (as :func:`controllers.hinf.backed_off`); the
    certified bound is then the backed-off one.

    Raises
    ------
    SpecError
        If ``initial_covariance`` has the wrong length or a non-positive entry.
    DesignError
        Infeasible, not optimal, or an unscaled LMI not negative definite
        (after the one rescaled retry described in
        :func:`~controllers.hinf.synthesize_hinf`).
    """
    n = vertices[0].n_states
    sigma = np.array(initial_covariance, dtype=float)
    if sigma.shape != (n,) or not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
        raise SpecError("initial_covariance", tuple(initial_covariance), f"{n} variances > 0")
    radius = region.radius(sample_time)
    dec = Decision(X=("sym", n), Y=("full", 1, n), Z=("sym", n))
    F = np.diag(np.sqrt(sigma))  # Sigma0 = F F'

    def lmis(models, out, X, Y, Z, F, T0):
        items = [("X > 0", -X), ("[[Z, F'], [F, X]] > 0", -block([[Z, F.T], [F, X]]))]
        for i, m in enumerate(models):
            items.append((f"guaranteed cost, vertex {i + 1}", guaranteed_cost_lmi(m, out, X, Y)))
            for label, G in region_lmis(m.A @ X + m.B2 @ Y, X, decay=region.min_decay_rate * T0,
                                        radius=radius * T0, damping=region.min_damping):
                items.append((f"{label}, vertex {i + 1}", G))
        return items

    c = _cost_scale(vertices, output, F)
    output = PerformanceOutput(output.C2 / math.sqrt(c), output.D2 / math.sqrt(c))
    sc = physical_scaling(state_names, vertices, time=time_scale(vertices, radius))
    def solve(sc: Scaling):
        return solve_lmis(decision=dec, objective=trace(dec["Z"]),
                          lmis=lmis([sc.servo(m) for m in vertices], sc.output(output),
                                    dec["X"], dec["Y"], dec["Z"], sc.factor(F), sc.time),
                          margin=margin, tolerance=tolerance)

    def accept(v, report: SolverReport, sc: Scaling):
        X_hat, Y_hat, Z_hat = dec.value("X", v), dec.value("Y", v), dec.value("Z", v)
        X_phys, Y_phys, Z_phys = sc.lyapunov(X_hat), sc.gain_numerator(Y_hat), sc.time * Z_hat
        residual = max(max_equilibrated_eigenvalue(G) for _, G in
                       lmis(vertices, output, X_phys, Y_phys, Z_phys, F, 1.0))
        return LQSolution(K=sc.gain(Y_hat @ np.linalg.inv(X_hat)),
                          cost_bound=c * float(np.trace(Z_phys)), X=X_phys / c, Y=Y_phys / c,
                          Z=c * Z_phys, report=report, residual=residual, scaling=sc), residual

    sol = solve_checked(design=design, decision=dec, scaling=sc, solve=solve, accept=accept)
    if backoff <= 0:
        return sol
    # off the boundary (as controllers.hinf.backed_off): trace(Z) fixed (1 + backoff) above the optimum,
    # a feasibility problem in the coordinates where the optimum's X is a multiple of I
    sc2 = sol.scaling.rewhitened(sol.scaling.scaled_lyapunov(sol.X * c))
    dec2 = Decision(X=("sym", n), Y=("full", 1, n), Z=("sym", n))
    X, Y, Z = dec2["X"], dec2["Y"], dec2["Z"]
    items = lmis([sc2.servo(m) for m in vertices], sc2.output(output), X, Y, Z, sc2.factor(F), sc2.time)
    bound_hat = (1.0 + backoff) * (sol.cost_bound / c) / sc2.time  # trace(Z_hat) of the backed-off bound
    items.append(("trace(Z) <= bound", trace(Z) - bound_hat))
    v, report = solve_lmis(decision=dec2, objective=None, lmis=items, margin=margin, tolerance=tolerance)
    if not report.optimal:
        raise DesignError(design, f"backed off to the cost bound {(1 + backoff) * sol.cost_bound:.6g}: "
                                  f"{failure(report)}")
    X_hat, Y_hat, Z_hat = dec2.value("X", v), dec2.value("Y", v), dec2.value("Z", v)
    X_phys, Y_phys, Z_phys = sc2.lyapunov(X_hat), sc2.gain_numerator(Y_hat), sc2.time * Z_hat
    residual = max(max_equilibrated_eigenvalue(G) for _, G in lmis(vertices, output, X_phys, Y_phys, Z_phys, F, 1.0))
    if not residual < 0:
        raise DesignError(design, f"an unscaled LMI is not negative definite at the backed-off solution "
                                  f"(largest equilibrated eigenvalue {residual:.3g})")
    return LQSolution(K=sc2.gain(Y_hat @ np.linalg.inv(X_hat)), cost_bound=c * float(np.trace(Z_phys)),
                      X=X_phys / c, Y=Y_phys / c, Z=c * Z_phys, report=report, residual=residual, scaling=sc2)


def _cost_scale(vertices: Sequence[ServoModel], output: PerformanceOutput, F: np.ndarray) -> float:
    """``trace(F' P F)`` of the LQR at the mean vertex: the cost is normalized by it.

    Dividing ``z`` by its square root makes the scaled objective of order one,
    so that Clarabel's relative tolerances and the margin ``eps`` mean the
    same thing whatever the weights. 1 if that LQR does not exist.
    """
    A = np.mean([m.A for m in vertices], axis=0)
    B = np.mean([m.B2 for m in vertices], axis=0)
    try:
        P = lqr(A, B, output.C2.T @ output.C2, output.D2.T @ output.D2).P
        c = float(np.trace(F.T @ P @ F))
    except (np.linalg.LinAlgError, ValueError):
        return 1.0
    return c if math.isfinite(c) and c > 0 else 1.0
