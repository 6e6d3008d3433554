"""A small linear time-invariant toolbox: the numbers the certificates and the refinement compute.

Plain matrices in, numbers out; nothing here knows a design. Continuous time:
Hurwitz stability (:func:`is_hurwitz`), the H-infinity norm by Hamiltonian
level sets (:func:`hinf_norm`, Boyd-Balakrishnan-Bruinsma, with
:func:`level_crossings` and :func:`interval_maxima` for the frequency search
between them), the LQ cost of a stable loop (:func:`lq_cost`), the
zero-order hold (:func:`zoh`). Discrete time: the spectral radius
(:func:`spectral_radius`) and the l1 norms of impulse responses
(:func:`l1_norms`).

References
----------
S. Boyd, V. Balakrishnan, P. Kabamba, "A bisection method for computing the
H-infinity norm of a transfer matrix and related problems", Math. Control
Signals Systems 2, 1989. N. A. Bruinsma, M. Steinbuch, "A fast algorithm to
compute the H-infinity norm of a transfer function matrix", Systems & Control
Letters 14, 1990.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar


def is_hurwitz(A: np.ndarray) -> bool:
    """Whether every eigenvalue of ``A`` has a negative real part."""
    return bool(np.linalg.eigvals(A).real.max() < 0)


def _sigma_max(A, B, C, D, w: float) -> float:
    n = A.shape[0]
    G = C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _sigma_max_at(A, B, C, D, ws: Sequence[float]) -> float:
    """``max over w in ws`` of :func:`_sigma_max`, the frequencies in one stacked solve (the same LAPACK calls)."""
    n = A.shape[0]
    w = np.asarray(ws, dtype=float)[:, None, None]
    X = np.linalg.solve(1j * w * np.eye(n) - A, np.broadcast_to(B, (w.shape[0], *B.shape)))
    return float(np.linalg.svd(C @ X + D, compute_uv=False)[:, 0].max())


def level_crossings(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, g: float,
                    rtol: float = 1e-8) -> np.ndarray:
    """The frequencies ``w >= 0`` (sorted) where a singular value of ``C (jwI - A)^-1 B + D`` equals ``g``.

    The imaginary eigenvalues of the Hamiltonian of level ``g`` (``g`` above
    ``sigma_max(D)``; real part within ``rtol`` of the largest eigenvalue's
    magnitude); none: ``sigma_max < g`` at every frequency (``A`` Hurwitz).
    """
    R = g * g * np.eye(D.shape[1]) - D.T @ D
    S = g * g * np.eye(D.shape[0]) - D @ D.T
    Ri = np.linalg.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    n = A.shape[0]
    H = np.empty((2 * n, 2 * n))  # the blocks copied in place (np.block's result, without its generic assembly)
    H[:n, :n], H[:n, n:] = Ah, g * B @ Ri @ B.T
    H[n:, :n], H[n:, n:] = -g * C.T @ np.linalg.solve(S, C), -Ah.T
    ev = np.linalg.eigvals(H)
    tol = rtol * max(1.0, float(np.abs(ev).max()))
    return np.sort(np.abs(ev[(np.abs(ev.real) <= tol) & (ev.imag >= 0)].imag))


def interval_maxima(f, edges: Sequence[float], level: float, xrtol: float) -> list[float]:
    """The maximizer of ``f`` in each interval between consecutive ``edges`` whose midpoint lies above ``level``.

    A bounded scalar search per interval, to ``xrtol`` times the interval's upper end.
    """
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        if hi <= lo or f(0.5 * (lo + hi)) <= level:
            continue
        r = minimize_scalar(lambda x: -f(x), bounds=(lo, hi), method="bounded",
                            options={"xatol": xrtol * max(hi, 1e-9)})
        out.append(float(r.x))
    return out


def hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None, *,
              rtol: float = 1e-7, max_iterations: int = 100) -> float:
    """``||C (sI - A)^-1 B + D||_inf`` by Hamiltonian level sets; ``inf`` if ``A`` is not Hurwitz.

    The returned value is attained at a frequency (a lower bound) and the
    Hamiltonian at ``(1 + 2 rtol)`` times it has no imaginary eigenvalue, so
    the norm lies in ``[value, value (1 + 2 rtol)]``.
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else np.asarray(D, dtype=float)
    if not is_hurwitz(A):
        return math.inf
    _, (scale, perm) = sla.matrix_balance(A, permute=False, separate=True)
    A = A * scale[None, :] / scale[:, None]
    B, C = B / scale[:, None], C * scale[None, :]
    poles = np.linalg.eigvals(A)
    candidates = [0.0] + [abs(p) for p in poles]
    lower = max(float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0,
                _sigma_max_at(A, B, C, D, candidates))
    if lower == 0.0:
        return 0.0
    for _ in range(max_iterations):
        w = level_crossings(A, B, C, D, (1.0 + 2.0 * rtol) * lower)
        if w.size == 0:
            return lower
        mids = [0.5 * (a + b) for a, b in zip(w[:-1], w[1:])] or [float(w[0])]
        new = _sigma_max_at(A, B, C, D, list(mids) + list(w))
        if not new > lower * (1.0 + rtol):
            return max(lower, new)
        lower = new
    return lower


#: Zero-order holds kept by :func:`zoh` (the oldest dropped first): the certificates, the margins and the
#: refinement discretize the same grid points for every design and every trial gain.
ZOH_MEMO_SIZE = 4096
_zoh_memo: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of ``x' = A x + B u`` under a zero-order hold of period ``T`` (new arrays, the caller's).

    Remembered by the exact bits of ``A``, ``B`` and ``T``: a repeated call returns copies of the first
    call's matrix exponential, the same bits without computing it again.
    """
    A, B = np.ascontiguousarray(A, dtype=float), np.ascontiguousarray(B, dtype=float)
    n, m = B.shape
    key = (A.shape, B.shape, A.tobytes(), B.tobytes(), float(T))
    held = _zoh_memo.get(key)
    if held is None:
        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = A, B
        E = sla.expm(M * T)
        held = (E[:n, :n].copy(), E[:n, n:].copy())
        if len(_zoh_memo) >= ZOH_MEMO_SIZE:
            del _zoh_memo[next(iter(_zoh_memo))]
        _zoh_memo[key] = held
    return held[0].copy(), held[1].copy()


def lq_cost(A_cl: np.ndarray, Q_cl: np.ndarray, covariance: np.ndarray) -> float:
    """``trace(Sigma0 P)``, ``A_cl' P + P A_cl + Q_cl = 0``; ``inf`` if ``A_cl`` is not Hurwitz."""
    if not is_hurwitz(A_cl):
        return math.inf
    P = sla.solve_continuous_lyapunov(A_cl.T, -Q_cl)
    return float(np.trace(covariance @ P))


def spectral_radius(M: np.ndarray) -> float:
    """``max |eig(M)|``."""
    return float(np.abs(np.linalg.eigvals(M)).max())


def l1_norms(M: np.ndarray, N: np.ndarray, c: np.ndarray, *, rtol: float = 1e-10,
             max_steps: int = 2_000_000) -> np.ndarray:
    """``sum_k |c M^k N_j|`` per column ``j`` (``inf`` if ``M`` is not Schur)."""
    if spectral_radius(M) >= 1.0:
        return np.full(N.shape[1], math.inf)
    block_len = 1024
    W = np.zeros((block_len, *N.shape))
    w = N.copy()
    for k in range(block_len):
        W[k] = w
        w = M @ w
    Mb = np.linalg.matrix_power(M, block_len)
    total = np.zeros(N.shape[1])
    W = W.transpose(1, 0, 2).reshape(M.shape[0], -1)  # (n, block_len * cols)
    for _ in range(max_steps // block_len):
        h = np.abs(c @ W).reshape(block_len, N.shape[1])
        part = h.sum(axis=0)
        total += part
        if np.all(part <= rtol * np.maximum(total, 1e-300)):
            break
        W = Mb @ W
    return total
