"""Vertex-dependent Lyapunov matrices: dilated (Finsler) LMIs with one common slack per condition.

Every condition of the designs is a quadratic form in ``xi = [x'; x; w]``
negative on the subspace ``x' = A_cl x + B1 w``, i.e. on the null space of
``N = [-I, A_cl, B1]``. Finsler's lemma turns it into one LMI with a free
slack ``F``: ``Theta(P) + F N + N' F' < 0``. ``P`` enters ``Theta`` linearly
and ``A_cl`` only ``N``, so with one ``P_i`` per vertex and one *common* ``F``
the LMI is affine in the polytope's coordinates: the vertices imply every
point, with the Lyapunov matrix ``P(alpha) = sum alpha_i P_i`` (de Oliveira,
Bernussou and Geromel 1999; the continuous-time form of Apkarian, Tuan and
Bernussou 2001, with the slack left free). For one vertex the lemma is
exact; with a common ``P_i = P`` it contains the quadratic (common-``X``)
conditions, so the bound is never worse than theirs for the same gain:

- bounded real (``||T_zw||_inf < gamma``), ``xi = [x'; x; w]``::

      [[He(F N) + [[0, P, 0], [P, 0, 0], [0, 0, -gamma^2 I]],  Cz'],
       [Cz,                                                   -I ]] < 0,
      Cz = [0, C2 + D2 K, 0];

- guaranteed cost (``J(x0) <= x0' P x0``), ``xi = [x'; x]``, ``Theta = [[0, P], [P, 0]]``
  and ``Cz = [0, C2 + D2 K]``; the bound on ``E[J]`` is ``max_i trace(Sigma0 P_i)``
  (``trace(Sigma0 P(alpha))`` is affine in ``alpha``);
- the pole region, each with its own ``P_i`` and slack: decay
  ``Theta = [[0, P], [P, 2 a P]]``, disc ``Theta = [[P / r, 0], [0, -r P]]``
  (the damping cone is not offered here).

With the gain ``K`` fixed the LMIs are linear in ``(P_i, F, gamma^2)``: the
*analysis* of a given gain (:func:`analyse`), valid over the whole box. With
the slacks fixed they are linear in ``(P_i, K, gamma^2)``: a *synthesis
step* (:func:`synthesis_step`). Alternating the two from the common-``X``
gain never raises the bound (each step's start is feasible for the next):
:func:`vertex_synthesis`. The law's structure is kept by fixing ``K``'s
zero entries. Everything is solved in the scaled coordinates of
:mod:`controllers.scaling` (a similarity and a time scaling: the norm is
unchanged, the cost is ``T0`` times the scaled one) and the LMIs are
re-evaluated at the solution in those coordinates, with ``K_hat`` recomputed
from the physical gain, before a bound is accepted.

Size: the dilated conditions, their analysis, synthesis step and alternation,
and the partitioned analysis of a box share one LMI builder (:func:`lmis`).

References
----------
M. C. de Oliveira, J. Bernussou, J. C. Geromel, "A new discrete-time robust
stability condition", Systems & Control Letters 37, 1999. P. Apkarian,
H. D. Tuan, J. Bernussou, "Continuous-time analysis, eigenstructure
assignment, and H2 synthesis with enhanced linear matrix inequalities (LMI)
characterizations", IEEE TAC 46(12), 2001.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.errors import DesignError, SpecError
from controllers.lmi import Affine, Decision, block, failure, max_equilibrated_eigenvalue, scaled_identity, solve_lmis, trace
from controllers.scaling import Scaling
from controllers.spec import PoleRegion

MAX_ALTERNATIONS = 6  # analysis / synthesis-step pairs of vertex_synthesis
ALTERNATION_RTOL = 2e-3  # stop when a pair lowers the bound by less than this fraction
RETRY_MARGIN = 100.0  # an analysis whose solution fails the re-evaluation is solved again with this times the margin
RETRY_TOLERANCE = 10.0  # ... and this times the solver tolerance (the re-evaluation, not the solver, certifies)
# (margin, tolerance) factors of an analysis' attempts: the looser tolerance alone first (the wider margin
# raises the bound: measured 4.74 against 4.16 on a sub-box of the matched hinf_backlash), then both
ANALYSIS_ATTEMPTS = ((1.0, 1.0), (1.0, RETRY_TOLERANCE), (RETRY_MARGIN, RETRY_TOLERANCE))
# An analysis' optimum lies on the boundary of its active LMIs: re-evaluated there, one is often positive
# by 1e-9 (equilibrated). Before any retry, the LMIs are solved once more with the bound fixed this
# fraction above the optimum and no objective: an interior-point method then ends near the analytic
# centre of that feasible set, strictly inside every LMI. Measured on the fronts of the paper's
# scenario: the certified bound 0.05 % above the optimum instead of the retries' 3-14 %, in two solves
# instead of three.
ANALYSIS_BACKOFF = 1e-3


@dataclass(frozen=True, eq=False)
class VertexBound:
    """A bound certified by vertex-dependent Lyapunov matrices for the gain ``K`` (physical units).

    ``bound`` is ``gamma`` (H-infinity) or the cost bound; ``residual`` the
    largest equilibrated eigenvalue of the LMIs re-evaluated at the solution
    (< 0); ``slacks`` the common slacks (scaled), the start of a synthesis step.
    """

    K: np.ndarray
    bound: float
    residual: float
    slacks: dict
    iterations: int = 0


def _he(M):
    return M + M.T


def _theta_perf(P, n: int, nw: int, gamma2, lq: bool):
    Z = np.zeros((n, n))
    if lq:
        return block([[Z, P], [P, Z]])
    return block([[Z, P, np.zeros((n, nw))], [P, Z, np.zeros((n, nw))],
                  [np.zeros((nw, n)), np.zeros((nw, n)), scaled_identity(gamma2, nw) * -1.0]])


def _region_thetas(P, region: PoleRegion, radius: float, time_unit: float):
    out = []
    Z = np.zeros(P.shape)
    if region.min_decay_rate > 0:
        out.append(("decay", block([[Z, P], [P, P * (2.0 * region.min_decay_rate * time_unit)]])))
    r = radius * time_unit
    if math.isfinite(r):
        out.append(("disc", block([[P * (1.0 / r), Z], [Z, P * (-r)]])))
    return out


def region_names(region: PoleRegion, radius: float) -> tuple[str, ...]:
    """The region conditions :func:`lmis` imposes (``decay``, ``disc``)."""
    if region.min_damping > 0:
        raise SpecError("region.min_damping", region.min_damping,
                        "0 with lyapunov = \"vertex\" (the damping cone is offered with the common X only)")
    return tuple(n for n, on in (("decay", region.min_decay_rate > 0), ("disc", math.isfinite(radius))) if on)


def decision(n: int, nw: int, n_vertices: int, regions: Sequence[str], *, lq: bool, gain: str,
             fed_back: Sequence[bool] | None = None) -> Decision:
    """Variables: ``P_i`` per condition and vertex, then the slacks (``gain = "fixed"``) or ``K`` (``"free"``)."""
    blocks = {}
    for c in ("perf", *regions):
        for i in range(n_vertices):
            blocks[f"P_{c}_{i}"] = ("sym", n)
    if gain == "fixed":
        blocks["F_perf"] = ("full", 2 * n + (0 if lq else nw), n)
        for c in regions:
            blocks[f"F_{c}"] = ("full", 2 * n, n)
    else:
        pattern = None if fed_back is None else np.asarray(fed_back, dtype=bool)[None, :]
        blocks["K"] = ("full", 1, n) if pattern is None else ("full", 1, n, pattern)
    blocks["bound"] = ("scalar",)
    return Decision(**blocks)


def _trace_with(S: np.ndarray, P):
    return trace(S @ P) if isinstance(P, Affine) else np.array([[np.trace(S @ P)]])


def lmis(models: Sequence[ServoModel], output: PerformanceOutput, *, K, slacks, P, bound, lq: bool,
         region: PoleRegion, radius: float, time_unit: float, covariance: np.ndarray | None = None):
    """Every LMI ``G < 0`` of the dilated conditions; ``K`` and ``slacks`` numbers or :class:`Affine`.

    ``P[c][i]`` is condition ``c``'s Lyapunov matrix at vertex ``i`` (``c`` is
    ``perf`` or a region name); ``bound`` is ``gamma^2`` (H-infinity) or the
    bound on ``trace(Sigma0 P_i)`` (LQ, ``covariance = Sigma0`` in the same coordinates).
    """
    n = models[0].n_states
    nw = models[0].B1.shape[1]
    nz = output.C2.shape[0]
    items = [(f"P_{c} > 0, vertex {i + 1}", -Pi) for c, Ps in P.items() for i, Pi in enumerate(Ps)]
    for i, m in enumerate(models):
        A_cl = m.A + m.B2 @ K
        C_cl = output.C2 + output.D2 @ K
        if lq:
            N = block([[-np.eye(n), A_cl]])
            Cz = block([[np.zeros((nz, n)), C_cl]])
            items.append((f"cost bound, vertex {i + 1}", _trace_with(covariance, P["perf"][i]) - bound))
        else:
            N = block([[-np.eye(n), A_cl, m.B1]])
            Cz = block([[np.zeros((nz, n)), C_cl, np.zeros((nz, nw))]])
        G = _theta_perf(P["perf"][i], n, nw, bound, lq) + _he(slacks["perf"] @ N)
        items.append((f"dilated {'guaranteed cost' if lq else 'bounded real'}, vertex {i + 1}",
                      block([[G, Cz.T], [Cz, -np.eye(nz)]])))
        Nr = block([[-np.eye(n), A_cl]])
        for c in (k for k in P if k != "perf"):
            theta = dict(_region_thetas(P[c][i], region, radius, time_unit))[c]
            items.append((f"dilated {c}, vertex {i + 1}", theta + _he(slacks[c] @ Nr)))
    return items


@dataclass(frozen=True)
class Problem:
    """What the dilated LMIs of one design need: the scaled vertices, output, region and covariance.

    ``cost_unit`` converts the scaled LQ bound into the physical one (``T0``
    times the normalization of the output); 1 for H-infinity.
    """

    models: tuple[ServoModel, ...]
    output: PerformanceOutput
    scaling: Scaling
    region: PoleRegion
    radius: float
    lq: bool
    covariance: np.ndarray | None = None
    cost_unit: float = 1.0
    fed_back: tuple[bool, ...] | None = None

    @classmethod
    def scaled(cls, *, vertices: Sequence[ServoModel], output: PerformanceOutput, scaling: Scaling,
               region: PoleRegion, sample_time: float, initial_covariance: Sequence[float] | None = None,
               cost_normalization: float = 1.0, fed_back: Sequence[bool] | None = None) -> "Problem":
        """The problem in the coordinates of ``scaling`` (``initial_covariance``: the LQ design)."""
        radius = region.radius(sample_time)
        region_names(region, radius)
        lq = initial_covariance is not None
        c = float(cost_normalization)
        out = PerformanceOutput(output.C2 / math.sqrt(c), output.D2 / math.sqrt(c)) if lq else output
        cov = None
        if lq:
            Ti = scaling.inverse
            cov = Ti @ np.diag(np.asarray(initial_covariance, dtype=float)) @ Ti.T
        return cls(models=tuple(scaling.servo(m) for m in vertices), output=scaling.output(out), scaling=scaling,
                   region=region, radius=radius, lq=lq, covariance=cov,
                   cost_unit=scaling.time * c if lq else 1.0,
                   fed_back=None if fed_back is None else tuple(bool(f) for f in fed_back))

    @property
    def regions(self) -> tuple[str, ...]:
        return region_names(self.region, self.radius)

    def scaled_gain(self, K: np.ndarray) -> np.ndarray:
        """``K_hat = K T / u0`` (the inverse of :meth:`~controllers.scaling.Scaling.gain`)."""
        return np.atleast_2d(np.asarray(K, dtype=float)) @ self.scaling.state / self.scaling.input

    def physical_bound(self, b: float) -> float:
        """``gamma`` from ``gamma^2``, or the physical cost bound from the scaled one."""
        return self.cost_unit * b if self.lq else math.sqrt(b)

    def _lmis(self, *, K, slacks, P, bound):
        return lmis(self.models, self.output, K=K, slacks=slacks, P=P, bound=bound, lq=self.lq,
                    region=self.region, radius=self.radius, time_unit=self.scaling.time,
                    covariance=self.covariance)

    def _P(self, dec: Decision, v=None):
        get = (lambda k: dec[k]) if v is None else (lambda k: dec.value(k, v))
        return {c: [get(f"P_{c}_{i}") for i in range(len(self.models))] for c in ("perf", *self.regions)}

    def _decision(self, gain: str) -> Decision:
        n, nw = self.models[0].n_states, self.models[0].B1.shape[1]
        return decision(n, nw, len(self.models), self.regions, lq=self.lq, gain=gain, fed_back=self.fed_back)


def _solve(problem: Problem, dec: Decision, *, K, slacks, margin: float, tolerance: float, design: str, what: str,
           inaccurate: bool = False, fixed_bound: float | None = None):
    """Solve; ``inaccurate=True`` also returns an ``optimal_inaccurate`` point (for a caller that re-evaluates it).

    ``fixed_bound``: no objective, the bound held below this value (scaled): the feasibility problem
    whose interior-point solution lies near the analytic centre (:data:`ANALYSIS_BACKOFF`).
    """
    items = problem._lmis(K=K, slacks=slacks, P=problem._P(dec), bound=dec["bound"])
    if fixed_bound is not None:
        items.append(("bound held", dec["bound"] - fixed_bound))
    v, report = solve_lmis(decision=dec, objective=None if fixed_bound is not None else dec["bound"], lmis=items,
                           margin=margin, tolerance=tolerance)
    if not (report.optimal or (inaccurate and v is not None and report.status == "optimal_inaccurate")):
        raise DesignError(design, f"{what}: {failure(report)}")
    return v


def _checked(problem: Problem, K_hat: np.ndarray, P, slacks, b: float, *, design: str, what: str) -> float:
    residual, label = max((max_equilibrated_eigenvalue(np.atleast_2d(G)), label)
                          for label, G in problem._lmis(K=K_hat, slacks=slacks, P=P, bound=b))
    if not residual < 0:
        raise DesignError(design, f"{what}: a dilated LMI ({label}) is not negative definite at the solution "
                                  f"(largest equilibrated eigenvalue {residual:.3g})")
    return residual


def analyse(problem: Problem, K: np.ndarray, *, margin: float, tolerance: float, design: str = "design",
            rtol: float = 1e-6) -> VertexBound:
    """The least bound the dilated LMIs certify for the fixed physical gain ``K`` over the whole polytope.

    The solver's bound is raised by ``rtol`` and every LMI is re-evaluated at
    ``K_hat`` computed from ``K``; if one is not negative definite there (the
    optimum lies on the boundary of the active LMIs), the LMIs are solved once
    more with the bound held :data:`ANALYSIS_BACKOFF` above the optimum and no
    objective (a point near the centre of what is left), and re-evaluated at
    that bound. If that fails too, or the first solve reached no bound, the
    LMIs are solved again with :data:`RETRY_TOLERANCE` times the solver's
    tolerance, then with :data:`RETRY_MARGIN` times the margin ``eps`` as well
    (:data:`ANALYSIS_ATTEMPTS`), and re-evaluated each time. A point is used
    even if Clarabel calls it ``optimal_inaccurate``: for a fixed gain the bound
    is certified by the re-evaluated LMIs (every one negative definite at that
    point), not by the solver's status; the bound may then be a little above
    the least one.

    Raises
    ------
    DesignError
        Infeasible (``K`` not robustly stable in the region, for these
        conditions), not optimal, or an LMI not negative definite when re-evaluated.
    """
    K_hat = problem.scaled_gain(K)
    dec = problem._decision("fixed")
    slack_names = ("perf", *problem.regions)
    what = "vertex-dependent analysis"
    reached = []  # the bound each solve reached (scaled), checked or not

    def attempt(wider: float, looser: float, *, inaccurate: bool, fixed_bound: float | None = None):
        v = _solve(problem, dec, K=K_hat, slacks={c: dec[f"F_{c}"] for c in slack_names},
                   margin=margin * wider, tolerance=tolerance * looser, design=design, what=what,
                   inaccurate=inaccurate, fixed_bound=fixed_bound)
        slacks = {c: dec.value(f"F_{c}", v) for c in slack_names}
        if fixed_bound is None:
            reached.append(float(dec.value("bound", v)[0, 0]))
        b = fixed_bound if fixed_bound is not None else reached[-1] * (1.0 + rtol)
        return b, slacks, _checked(problem, K_hat, problem._P(dec, v), slacks, b, design=design, what=what)

    try:
        b, slacks, residual = attempt(*ANALYSIS_ATTEMPTS[0], inaccurate=True)
    except DesignError:
        try:  # the backed-off centre (ANALYSIS_BACKOFF), when the first solve reached a bound
            if not reached:
                raise
            b, slacks, residual = attempt(*ANALYSIS_ATTEMPTS[0], inaccurate=True,
                                          fixed_bound=reached[0] * (1.0 + ANALYSIS_BACKOFF))
        except DesignError:
            for i, (wider, looser) in enumerate(ANALYSIS_ATTEMPTS[1:], start=1):
                try:
                    b, slacks, residual = attempt(wider, looser, inaccurate=True)
                    break
                except DesignError:
                    if i == len(ANALYSIS_ATTEMPTS) - 1:
                        raise  # inaccurate, or the optimum on an LMI's boundary: the next attempt widens
    return VertexBound(K=np.atleast_2d(np.asarray(K, dtype=float)), bound=problem.physical_bound(b),
                       residual=residual, slacks=slacks)


def synthesis_step(problem: Problem, slacks: dict, *, margin: float, tolerance: float,
                   design: str = "design") -> np.ndarray:
    """The gain (physical) minimizing the bound with the slacks fixed: ``(P_i, K, bound)`` free."""
    dec = problem._decision("free")
    v = _solve(problem, dec, K=dec["K"], slacks=slacks, margin=margin, tolerance=tolerance, design=design,
               what="vertex-dependent synthesis step")
    return problem.scaling.gain(dec.value("K", v))


def vertex_synthesis(problem: Problem, K0: np.ndarray, *, margin: float, tolerance: float,
                     design: str = "design") -> VertexBound:
    """Alternate :func:`analyse` and :func:`synthesis_step` from ``K0`` (the common-``X`` gain).

    Each pair starts from a point feasible for it, so the certified bound
    never rises; a step whose analysis fails or does not lower the bound is
    discarded. Stops after :data:`MAX_ALTERNATIONS` pairs or when a pair gains
    less than :data:`ALTERNATION_RTOL`. Returns the best analysed gain.
    """
    best = analyse(problem, K0, margin=margin, tolerance=tolerance, design=design)
    for it in range(1, MAX_ALTERNATIONS + 1):
        try:
            K = synthesis_step(problem, best.slacks, margin=margin, tolerance=tolerance, design=design)
            new = analyse(problem, K, margin=margin, tolerance=tolerance, design=design)
        except DesignError:
            break
        if not new.bound < best.bound:
            break
        gain = 1.0 - new.bound / best.bound
        best = VertexBound(K=new.K, bound=new.bound, residual=new.residual, slacks=new.slacks, iterations=it)
        if gain < ALTERNATION_RTOL:
            break
    return best


def sub_box(vertices: Sequence[ServoModel], lower: Sequence[float], upper: Sequence[float]) -> list[ServoModel]:
    """The corners of the sub-box ``[lower, upper]`` (fractions of the first two axes) of a box of vertices.

    ``vertices`` are the ``2^k`` corners of a box on which the model is
    affine, in binary order (vertex ``i``'s axis ``j`` at its upper end when
    bit ``j`` of ``i`` is set; the inertia box's order, ``J_d`` then ``J_l``,
    then any further axis such as the friction scale). The sub-box divides
    the first two axes only; its corners are affine interpolations, exact on
    an affine model, so a bound on every sub-box is a bound on the box.
    """
    N = len(vertices)
    k = N.bit_length() - 1
    if N != 1 << k or k < 2:
        raise ValueError(f"{N} vertices: a box needs 2^k of them, k >= 2")
    out = []
    for i in range(N):
        frac = [(upper[j] if i >> j & 1 else lower[j]) for j in range(2)]
        w = np.ones(N)
        for c in range(N):
            for j in range(2):
                w[c] *= frac[j] if c >> j & 1 else 1.0 - frac[j]
            for j in range(2, k):
                w[c] *= 1.0 if (c >> j & 1) == (i >> j & 1) else 0.0
        out.append(ServoModel(*(sum(wc * getattr(m, a) for wc, m in zip(w, vertices)) for a in ("A", "B1", "B2"))))
    return out


def box_analysis(vertices: Sequence[ServoModel], K: np.ndarray, *, goal: float, max_boxes: int, margin: float,
                 tolerance: float, design: str = "design", **problem) -> tuple[float, float, int]:
    """:func:`analyse` on a partition of the box, refined where the bound is above ``goal``.

    Starts with the whole box; while the largest sub-box bound exceeds
    ``goal`` and fewer than ``max_boxes`` sub-boxes were analysed, the worst
    sub-box is split into four (halving the first two axes, :func:`sub_box`).
    The sub-boxes cover the box and each bound holds on its own, so the box's
    bound is the largest: ``(bound, residual, boxes analysed)``. A sub-box
    keeps its parent's bound where its own solve certifies more (the
    parent's certificate holds on it: the LMIs are affine in the box's
    coordinates; a sub-box solved with the retry's wider margin can come out
    above its parent). ``problem``
    are the keyword arguments of :meth:`Problem.scaled` other than ``vertices``.
    """
    def run(lo, hi, parent=math.inf):
        r = analyse(Problem.scaled(vertices=sub_box(vertices, lo, hi), **problem), K, margin=margin,
                    tolerance=tolerance, design=design)
        return (min(r.bound, parent), r.residual, lo, hi)

    leaves, analysed = [run((0.0, 0.0), (1.0, 1.0))], 1
    while analysed + 4 <= max_boxes:
        leaves.sort(key=lambda x: -x[0])
        if leaves[0][0] <= goal:
            break
        parent, _, lo, hi = leaves.pop(0)
        mid = tuple(0.5 * (a + b) for a, b in zip(lo, hi))
        for qa in ((lo[0], mid[0]), (mid[0], hi[0])):
            for qb in ((lo[1], mid[1]), (mid[1], hi[1])):
                leaves.append(run((qa[0], qb[0]), (qa[1], qb[1]), parent))
        analysed += 4
    return max(x[0] for x in leaves), max(x[1] for x in leaves), analysed
