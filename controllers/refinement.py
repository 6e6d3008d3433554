"""Refinement of an LMI gain on the true objective: the worst case over the box's points.

The LMI bound is an upper bound; the objective a design stands for is the
*true* worst case over the polytope: ``max_i ||T_zw,i||_inf`` of the closed
loops ``(A_i + B2_i K, B1_i, C2 + D2 K)`` (H-infinity designs), or
``max_i trace(Sigma0 P_i)`` with ``A_cl,i' P_i + P_i A_cl,i + C_cl' C_cl = 0``
(guaranteed-cost LQ), over the vertices and the dense grid the caller gives.
:func:`refine` minimizes that max from the LMI gain by a local nonsmooth
method, keeping the law's structure (the zero entries of ``K`` stay zero)
and the pole region at every point:

- the max is written as an epigraph, ``min t`` subject to ``t >= f_i(K)``
  for the points of an active set (the vertices and the worst grid points),
  and the region as ``Re lambda <= -a``, ``|lambda|^2 <= r^2`` for every
  closed-loop eigenvalue there; scipy's SLSQP solves it with exact gradients:
  of a norm, ``d sigma = Re(u^H dT(j w*) v)`` from the singular vectors at
  the peak frequency ``w*``; of the cost, ``2 (D2' C_cl + B2' P) L`` with
  ``L`` the closed loop's Gramian of ``Sigma0``; of an eigenvalue, ``w^H B2 dK v / (w^H v)``;
- a step is taken if the active points' true max falls by a tenth of the
  predicted fall and the region holds at every active point; otherwise the
  proximal weight is halved (a shorter step), up to
  :data:`controllers.descent.BACKTRACKS` times, before the descent stops
  (:mod:`controllers.descent`);
- after each descent every point is evaluated; a grid point worse than the
  active set's max joins it and the problem is solved again;
- a descent's last gain is accepted only if its true max over every point
  is below the best so far and the region holds at every point; if nothing
  is accepted the start is kept. A refinement never ends worse than its start.
- ``loop = "sampled"`` (the default) minimizes the objective of the loop that
  runs (:mod:`controllers.sampled_objective`), ``"continuous"`` that of the
  continuous-time design model; the pole region is the latter's in both.

Everything runs in the scaled coordinates of :mod:`controllers.scaling`
(the norm is invariant, the cost is ``T0`` times the scaled one).

The refinement is a deterministic function of its inputs, and a search asks
for the same one more than once (the effort matching designs its root
uncertified, then confirms it on the twin, then certifies it): each process
keeps the last :data:`MEMO_SIZE` refinements, keyed on every input's bytes,
and hands back the same result (:attr:`Refinement.seconds` is the time it took
when it ran).
"""

from __future__ import annotations

import hashlib
import math
import pickle
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.descent import descend
from controllers.lti import hinf_norm, interval_maxima, is_hurwitz
from controllers.sampled_objective import (PEAK_BAND, HeldPoint, sampled_hinf_pieces, sampled_hinf_value,
                                           sampled_lq_value_and_gradient)
from controllers.scaling import Scaling
from controllers.spec import OBJECTIVE_LOOPS, PoleRegion

ACTIVE_GRID_POINTS = 2  # worst grid points that join the vertices in the first active set
MAX_ROUNDS = 3  # solves, each adding the grid points worse than the active set's max
MEMO_SIZE = 64  # refinements a process keeps (a few kB each)
REGION_INSET = 1e-6  # the refined poles keep this fraction inside the region (strictly in it)


def _sigma(A, B, C, w: float) -> float:
    return float(np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B), compute_uv=False)[0])


def _peaks(A, B, C, value: float, rel: float) -> list[float]:
    """The frequencies of the local maxima of ``sigma_max(T(jw))`` above ``(1 - rel) value``.

    The Hamiltonian at that level has imaginary eigenvalues where ``sigma_max``
    crosses it: each interval between crossings where it lies above holds one
    such peak, found by a bounded scalar search.
    """
    g = value * (1.0 - rel)
    H = np.block([[A, B @ B.T / g], [-C.T @ C / g, -A.T]])
    ev = np.linalg.eigvals(H)
    tol = 1e-6 * max(1.0, float(np.abs(ev).max()))
    w = np.sort(np.abs(ev[(np.abs(ev.real) <= tol) & (ev.imag >= 0)].imag))
    edges = [0.0, *w, (2.0 * w[-1] if len(w) else 1.0)]
    out = interval_maxima(lambda x: _sigma(A, B, C, x), edges, g, 1e-7)
    if not out or _sigma(A, B, C, 0.0) >= max(_sigma(A, B, C, x) for x in out):
        out.append(0.0)
    return out


def hinf_pieces(m: ServoModel, output: PerformanceOutput, K: np.ndarray, rel: float = PEAK_BAND):
    """``||T_zw||_inf`` of ``u = K x`` on ``m`` and ``(sigma, gradient)`` at every peak within ``rel`` of it.

    The norm is nonsmooth where two peaks are equal: the descent linearizes
    every near-maximal peak (its gradient ``Re(u^H dT(j w_k) v)``). ``inf``
    and no pieces if the loop is unstable.
    """
    A, C = m.A + m.B2 @ K, output.C2 + output.D2 @ K
    value = hinf_norm(A, m.B1, C)
    if not math.isfinite(value):
        return value, [(value, np.zeros_like(K))]
    n = A.shape[0]
    pieces = []
    for w in _peaks(A, m.B1, C, value, rel):
        Phi = np.linalg.inv(1j * w * np.eye(n) - A)
        U, S, Vh = np.linalg.svd(C @ Phi @ m.B1)
        u, v = U[:, 0], Vh[0].conj()
        x = Phi @ m.B1 @ v
        a = u.conj() @ output.D2 + (u.conj() @ C @ Phi) @ m.B2
        pieces.append((float(S[0]), np.real(a[0] * x)[None, :]))
    return value, pieces


def hinf_value_and_gradient(m: ServoModel, output: PerformanceOutput, K: np.ndarray):
    """``||T_zw||_inf`` of ``u = K x`` on ``m`` and its gradient in ``K`` (1 x n) at the peak; ``inf`` if unstable."""
    value, pieces = hinf_pieces(m, output, K)
    return value, max(pieces, key=lambda p: p[0])[1]


def lq_value_and_gradient(m: ServoModel, output: PerformanceOutput, K: np.ndarray, covariance: np.ndarray):
    """``trace(Sigma0 P)`` of ``u = K x`` on ``m`` and its gradient in ``K``; ``inf`` if unstable."""
    A, C = m.A + m.B2 @ K, output.C2 + output.D2 @ K
    if not is_hurwitz(A):
        return math.inf, np.zeros_like(K)
    P = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    L = sla.solve_continuous_lyapunov(A, -covariance)
    return float(np.trace(covariance @ P)), 2.0 * (output.D2.T @ C + m.B2.T @ P) @ L


def region_margins(A: np.ndarray, region: PoleRegion, radius: float, time_unit: float,
                   inset: float = REGION_INSET) -> np.ndarray:
    """``-a - Re(lambda)`` and ``r^2 - |lambda|^2`` (and the cone's) for every eigenvalue: all >= 0 in the region.

    The region is shrunk by ``inset`` (decay ``a (1 + inset)``, radius ``r (1 - inset)``).
    """
    lam = np.linalg.eigvals(A)
    out = [-region.min_decay_rate * (1.0 + inset) * time_unit - lam.real]
    r = radius * time_unit * (1.0 - inset)
    if math.isfinite(r):
        out.append(r * r - np.abs(lam) ** 2)
    if region.min_damping > 0:
        out.append(-lam.real * math.sqrt(1 - region.min_damping ** 2) - region.min_damping * np.abs(lam.imag))
    return np.concatenate(out)


def _region_jacobian(m: ServoModel, K: np.ndarray, region: PoleRegion, radius: float, time_unit: float,
                     free: np.ndarray) -> np.ndarray:
    A = m.A + m.B2 @ K
    lam, W, V = sla.eig(A, left=True, right=True)
    rows_re, rows_abs, rows_cone = [], [], []
    for j in range(len(lam)):
        v, w = V[:, j], W[:, j]
        dlam = (w.conj() @ m.B2)[0] * v / (w.conj() @ v)  # d lambda / d K (per entry of K)
        rows_re.append(-dlam.real)
        rows_abs.append(-2.0 * np.real(np.conj(lam[j]) * dlam))
        if region.min_damping > 0:
            s, c = math.sqrt(1 - region.min_damping ** 2), region.min_damping
            rows_cone.append(-dlam.real * s - c * np.sign(lam[j].imag) * dlam.imag)
    rows = rows_re + (rows_abs if math.isfinite(radius * time_unit) else []) + rows_cone
    return np.array(rows)[:, free]


@dataclass(frozen=True, eq=False)
class Refinement:
    """The result of :func:`refine`: gains (physical) and the true worst case before and after."""

    K_start: np.ndarray
    K: np.ndarray
    start_worst: float
    worst: float
    worst_point: int  # index into the points of the worst case of K
    accepted: bool  # False: the refinement did not improve and K is K_start
    rounds: int
    iterations: int
    seconds: float = math.nan  # wall time the refinement took when it ran (also when handed back from the memo)

    @property
    def improvement(self) -> float:
        """``1 - worst / start_worst``: the fraction the refinement took off the true worst case."""
        return 1.0 - self.worst / self.start_worst


_MEMO: OrderedDict[bytes, Refinement] = OrderedDict()


def refine(*, points: Sequence[ServoModel], n_vertices: int, output: PerformanceOutput, K0: np.ndarray,
           scaling: Scaling, region: PoleRegion, sample_time: float, fed_back: Sequence[bool] | None = None,
           initial_covariance: Sequence[float] | None = None, loop: str = "sampled") -> Refinement:
    """Minimize the true worst case over ``points`` (the first ``n_vertices`` are the vertices) from ``K0``.

    ``initial_covariance`` given: the LQ cost (``robust_lq``); else the
    H-infinity norm. ``loop``: ``"sampled"``, the objective of the loop that
    runs (state sampled at ``sample_time``, torque held:
    :mod:`controllers.sampled_objective`), or ``"continuous"``, the
    continuous-time design model's. The pole region is the continuous-time
    design model's in both. The gains are physical (``u = K x_e``). The same
    inputs give the same result, from the process's memo (module docstring).
    """
    if loop not in OBJECTIVE_LOOPS:
        raise ValueError(f"loop {loop!r}: one of {', '.join(OBJECTIVE_LOOPS)}")
    args = dict(points=tuple(points), n_vertices=int(n_vertices), output=output,
                K0=np.atleast_2d(np.asarray(K0, dtype=float)), scaling=scaling, region=region,
                sample_time=float(sample_time), fed_back=None if fed_back is None else tuple(bool(b) for b in fed_back),
                initial_covariance=None if initial_covariance is None else tuple(float(c) for c in initial_covariance),
                loop=loop)
    key = hashlib.sha256(pickle.dumps(args, protocol=pickle.HIGHEST_PROTOCOL)).digest()
    if key in _MEMO:
        _MEMO.move_to_end(key)
        return _MEMO[key]
    t0 = time.perf_counter()
    r = _refine(**args)
    for a in (r.K_start, r.K):
        a.setflags(write=False)
    r = replace(r, seconds=time.perf_counter() - t0)
    _MEMO[key] = r
    while len(_MEMO) > MEMO_SIZE:
        _MEMO.popitem(last=False)
    return r


def _refine(*, points, n_vertices, output, K0, scaling, region, sample_time, fed_back, initial_covariance,
            loop) -> Refinement:
    sc = scaling
    pts = [sc.servo(m) for m in points]
    out = sc.output(output)
    radius = region.radius(sample_time)
    lq = initial_covariance is not None
    cov = None
    if lq:
        cov = sc.inverse @ np.diag(np.asarray(initial_covariance, dtype=float)) @ sc.inverse.T
    unit = sc.time if lq else 1.0
    n = pts[0].n_states
    free = np.ones(n, dtype=bool) if fed_back is None else np.asarray(fed_back, dtype=bool)
    K0_hat = np.atleast_2d(np.asarray(K0, dtype=float)) @ sc.state / sc.input
    K0_hat = np.where(free[None, :], K0_hat, 0.0)

    def gain(p):
        K = np.zeros((1, n))
        K[0, free] = p
        return K

    cache: dict = {}  # (point, gain) -> (value, pieces)
    norms: dict = {}  # (point, gain) -> value, of the gains whose pieces were not asked for
    sampled = loop == "sampled"
    held = [HeldPoint.of(m, out, sample_time / sc.time) for m in pts] if sampled else None

    def f(i, K):  # the descent asks for a point's value and its pieces more than once: computed once
        key = (i, K.tobytes())
        if key not in cache:
            if len(cache) > 4096:
                cache.clear()
            if lq:
                value, grad = (sampled_lq_value_and_gradient(held[i], K, cov) if sampled
                               else lq_value_and_gradient(pts[i], out, K, cov))
                cache[key] = (value, [(value, grad)])
            else:
                cache[key] = (sampled_hinf_pieces(held[i], out, K, value=norms.pop(key, None)) if sampled
                              else hinf_pieces(pts[i], out, K))
        return cache[key]

    def value(i, K):
        key = (i, K.tobytes())
        hit = cache.get(key)
        if hit is not None:
            return hit[0]
        if lq:
            return f(i, K)[0]
        if key not in norms:
            if len(norms) > 4096:
                norms.clear()
            m = pts[i]
            norms[key] = (sampled_hinf_value(held[i], out, K) if sampled
                          else hinf_norm(m.A + m.B2 @ K, m.B1, out.C2 + out.D2 @ K))
        return norms[key]

    def evaluate_all(K):
        return np.array([value(i, K) for i in range(len(pts))])

    def in_region(K):
        return all(region_margins(m.A + m.B2 @ K, region, radius, sc.time).min() >= 0 for m in pts)

    start = evaluate_all(K0_hat)
    start_worst = float(start.max())
    scale = start_worst
    grid_order = np.argsort(-start[n_vertices:]) + n_vertices
    active = list(range(n_vertices)) + [int(i) for i in grid_order[:ACTIVE_GRID_POINTS]]
    best_K, best_all = K0_hat, start
    rounds = iterations = 0
    for rounds in range(1, MAX_ROUNDS + 1):
        K, its = descend(best_K, active, f=f, value=value, free=free, margins=lambda K, i: region_margins(
            pts[i].A + pts[i].B2 @ K, region, radius, sc.time), margin_jac=lambda K, i: _region_jacobian(
            pts[i], K, region, radius, sc.time, free))
        iterations += its
        values = evaluate_all(K)
        if values.max() < best_all.max() and in_region(K):
            best_K, best_all = K, values
        worse = [i for i in np.argsort(-values) if i not in active and values[i] > values[active].max()]
        if not worse:
            break
        active += [int(i) for i in worse[:ACTIVE_GRID_POINTS]]
    accepted = bool(best_all.max() < start_worst)
    return Refinement(K_start=sc.gain(K0_hat), K=sc.gain(best_K), start_worst=unit * start_worst,
                      worst=unit * float(best_all.max()), worst_point=int(np.argmax(best_all)),
                      accepted=accepted, rounds=rounds, iterations=iterations)
