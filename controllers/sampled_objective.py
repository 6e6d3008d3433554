"""A design's objective in the sampled loop that runs: its value and its gradient in the gain.

The loop that runs samples the state at the control period ``T`` and holds
the torque ``u_k = K x_k`` over ``[t_k, t_{k+1})`` (no computation delay:
the runtime law's). On a design model ``x' = A x + B1 w + B2 u`` with
``z = C2 x + D2 u``, held like the torque (:mod:`controllers.sampled_norm`),
that loop is ``x_{k+1} = (Phi + G2 K) x_k + G1 w_k``, and a design's
objective there is

- the H-infinity norm of ``w -> z``,
  ``sup_theta sigma_max(C_K (e^{j theta} I - A_K)^-1 G1)`` with
  ``A_K = Phi + G2 K``, ``C_K = C2 + D2 K``; its gradient at a peak
  ``theta*`` is ``Re(a x^T)`` with ``a = u^H (D2 + C_K R G2)``,
  ``x = R G1 v``, ``R = (e^{j theta*} I - A_K)^-1`` and ``u``, ``v`` the
  singular vectors there (the same law as the continuous norm's);
- the LQ cost of the continuous ``z`` over the held loop,
  ``E integral_0^inf z' z dt = trace(Sigma0 P)`` for ``x_0`` of covariance
  ``Sigma0``, with ``P = A_K' P A_K + N' W N``, ``N = [I; K]`` and
  ``W = integral_0^T E(t)' [C2 D2]' [C2 D2] E(t) dt``,
  ``E(t) = expm([[A, B2], [0, 0]] t)`` (Van Loan 1978: the cost between the
  samples, exactly); its gradient ``2 ((W N)_u + G2' P A_K) L`` with
  ``L = A_K L A_K' + Sigma0`` and ``(W N)_u`` the rows of the torque.

:class:`HeldPoint` computes the parts that do not depend on ``K`` once per
point (the zero-order hold and ``W``). The norm's value is
:func:`controllers.sampled_norm.discrete_hinf_norm` (Hamiltonian-certified);
its peaks are found from the Hamiltonian of the bilinear map of the loop
(crossings of a level just below the norm), each polished by a scalar search.

Reference
---------
C. F. Van Loan, "Computing integrals involving the matrix exponential",
IEEE TAC 23(3), 1978.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.lti import interval_maxima, level_crossings, zoh
from controllers.sampled_norm import discrete_hinf_norm

PEAK_BAND = 0.02  # peaks of sigma_max within this fraction of the norm are linearized together


@dataclass(frozen=True, eq=False)
class HeldPoint:
    """One point's model held at period ``T``: ``Phi``, ``G2`` (torque), ``G1`` (``w``) and the cost's ``W``."""

    Phi: np.ndarray
    G2: np.ndarray
    G1: np.ndarray
    W: np.ndarray

    @classmethod
    def of(cls, m: ServoModel, output: PerformanceOutput, sample_time: float) -> "HeldPoint":
        n, nu = m.A.shape[0], m.B2.shape[1]
        Phi, Gam = zoh(m.A, np.hstack([m.B2, m.B1]), sample_time)
        F = np.zeros((n + nu, n + nu))
        F[:n, :n], F[:n, n:] = m.A, m.B2
        CD = np.hstack([output.C2, output.D2])
        k = n + nu
        M = sla.expm(np.block([[-F.T, CD.T @ CD], [np.zeros((k, k)), F]]) * sample_time)
        W = M[k:, k:].T @ M[:k, k:]
        return cls(Phi=Phi, G2=Gam[:, :nu], G1=Gam[:, nu:], W=0.5 * (W + W.T))

    def loop(self, output: PerformanceOutput, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A_K, C_K)`` of the loop closed by ``u_k = K x_k``."""
        return self.Phi + self.G2 @ K, output.C2 + output.D2 @ K


def _sigma(A, B, C, theta: float) -> float:
    n = A.shape[0]
    return float(np.linalg.svd(C @ np.linalg.solve(np.exp(1j * theta) * np.eye(n) - A, B), compute_uv=False)[0])


def _peaks(A, B, C, value: float, rel: float) -> list[float]:
    """The angles ``theta`` in ``[0, pi]`` of the local maxima of ``sigma_max`` above ``(1 - rel) value``."""
    n = A.shape[0]
    Ai = np.linalg.inv(A + np.eye(n))
    Ac, Bc = (A - np.eye(n)) @ Ai, math.sqrt(2.0) * Ai @ B
    Cc, Dc = math.sqrt(2.0) * C @ Ai, -C @ Ai @ B
    # the level must stay above sigma_max at theta = pi (the map's D): a peak there is the end point's
    g0 = value * (1.0 - rel)
    g = max(g0, (1.0 + 1e-6) * float(np.linalg.svd(Dc, compute_uv=False)[0]))
    theta = 2.0 * np.arctan(level_crossings(Ac, Bc, Cc, Dc, g, rtol=1e-6))  # s = j tan(theta / 2)
    sigma = lambda x: _sigma(A, B, C, x)  # noqa: E731
    out = interval_maxima(sigma, [0.0, *theta, math.pi], g, 1e-9)
    for end in (0.0, math.pi):
        if _sigma(A, B, C, end) >= g0 and all(abs(end - x) > 1e-9 for x in out):
            out.append(end)
    return out


def sampled_hinf_value(p: HeldPoint, output: PerformanceOutput, K: np.ndarray) -> float:
    """The sampled loop's ``||w -> z||_inf`` (``inf`` if the loop is not Schur stable)."""
    A, C = p.loop(output, K)
    return discrete_hinf_norm(A, p.G1, C, np.zeros((C.shape[0], p.G1.shape[1])))


def sampled_hinf_pieces(p: HeldPoint, output: PerformanceOutput, K: np.ndarray, rel: float = PEAK_BAND,
                        value: float | None = None):
    """The sampled loop's norm and ``(sigma, gradient)`` at every peak within ``rel`` of it.

    ``inf`` and no useful piece if the loop is not Schur stable. ``value``:
    the norm, if :func:`sampled_hinf_value` already computed it for ``K``.
    """
    A, C = p.loop(output, K)
    if value is None:
        value = discrete_hinf_norm(A, p.G1, C, np.zeros((C.shape[0], p.G1.shape[1])))
    if not math.isfinite(value):
        return value, [(value, np.zeros_like(K))]
    n = A.shape[0]
    pieces = []
    for theta in _peaks(A, p.G1, C, value, rel):
        R = np.linalg.inv(np.exp(1j * theta) * np.eye(n) - A)
        U, S, Vh = np.linalg.svd(C @ R @ p.G1)
        u, v = U[:, 0], Vh[0].conj()
        x = R @ p.G1 @ v
        a = u.conj() @ output.D2 + (u.conj() @ C @ R) @ p.G2
        pieces.append((float(S[0]), np.real(a[0] * x)[None, :]))
    if not pieces:  # the level set found no peak (a flat response): the value with no descent direction
        pieces.append((value, np.zeros_like(K)))
    return value, pieces


def sampled_lq_value_and_gradient(p: HeldPoint, K: np.ndarray, covariance: np.ndarray):
    """``trace(Sigma0 P)`` of the held loop (module docstring) and its gradient in ``K``; ``inf`` if unstable."""
    K = np.atleast_2d(K)
    n = K.shape[1]
    A = p.Phi + p.G2 @ K
    if np.abs(np.linalg.eigvals(A)).max() >= 1.0:
        return math.inf, np.zeros_like(K)
    N = np.vstack([np.eye(n), K])
    Q = N.T @ p.W @ N
    P = sla.solve_discrete_lyapunov(A.T, 0.5 * (Q + Q.T))
    L = sla.solve_discrete_lyapunov(A, covariance)
    grad = 2.0 * ((p.W @ N)[n:, :] + p.G2.T @ P @ A) @ L
    return float(np.trace(covariance @ P)), grad
