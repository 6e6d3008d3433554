"""The H-infinity norm of a design's performance channel in the sampled loop: discrete time, exactly.

The LMI synthesis bounds the continuous-time design model's norm
``||T_zw||_inf`` of ``(A + B2 K, B1, C2 + D2 K)``; the loop that runs is
sampled (the refinement minimizes that loop's norm by default:
:mod:`controllers.sampled_objective`). This module gives the same channel in
that loop, at every point of the box, without and with a computation delay,
so that the gap is visible in numbers:

- the design model (plant and tracking integrator) under a zero-order hold
  of period ``T`` (:func:`controllers.lti.zoh`), the exogenous input
  ``w`` held over each period like the torque;
- the state feedback ``u_k = K x_k`` at the samples (``delay = 0``), or
  ``u_k = K x_{k-1}`` with one sample of computation delay (``delay = 1``:
  the state is ``[x_k, u_{k-1}]``, ``z_k = C2 x_k + D2 u_{k-1}``, the torque
  applied);
- the norm ``sup_theta sigma_max(G(e^{j theta}))`` by the bilinear (Cayley)
  map ``z = (1 + s) / (1 - s)``, which carries the unit circle onto the
  imaginary axis one to one and preserves the norm: the continuous-time
  Hamiltonian test (:func:`controllers.lti.hinf_norm`) certifies it
  (attained at a frequency, and no crossing of the level ``(1 + 2 rtol)``
  times it). An unstable sampled loop (spectral radius >= 1) has norm ``inf``.

This is a state-feedback loop on the design model, not the runtime law's
estimators (their loop is :mod:`controllers.loop_certificate`'s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.lti import hinf_norm, zoh


def discrete_hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> float:
    """``max over |z| = 1`` of ``sigma_max(C (zI - A)^-1 B + D)``; ``inf`` if ``A`` is not Schur stable."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    if np.abs(np.linalg.eigvals(A)).max() >= 1.0:
        return math.inf
    n = A.shape[0]
    Ai = np.linalg.inv(A + np.eye(n))  # A has no eigenvalue at -1 (Schur stable)
    return hinf_norm((A - np.eye(n)) @ Ai, math.sqrt(2.0) * Ai @ B, math.sqrt(2.0) * C @ Ai, D - C @ Ai @ B)


def sampled_closed_loop(m: ServoModel, output: PerformanceOutput, K: np.ndarray, sample_time: float,
                        delay: int, *, held: tuple[np.ndarray, np.ndarray] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of ``w -> z`` in the sampled state-feedback loop (module docstring), ``delay`` 0 or 1.

    ``held``: ``zoh(A, [B2, B1], T)`` of ``m`` if already computed.
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    nu, nw = m.B2.shape[1], m.B1.shape[1]
    Phi, Gam = held if held is not None else zoh(m.A, np.hstack([m.B2, m.B1]), sample_time)
    G2, G1 = Gam[:, :nu], Gam[:, nu:]
    D = np.zeros((output.C2.shape[0], nw))
    if delay == 0:
        return Phi + G2 @ K, G1, output.C2 + output.D2 @ K, D
    if delay != 1:
        raise ValueError(f"delay {delay}: 0 or 1 samples")
    A = np.block([[Phi, G2], [K, np.zeros((nu, nu))]])
    B = np.vstack([G1, np.zeros((nu, nw))])
    C = np.hstack([output.C2, output.D2])
    return A, B, C, D


def sampled_worst_case(points: Sequence[ServoModel], output: PerformanceOutput, K: np.ndarray,
                       sample_time: float, delays: Sequence[int] = (0, 1)) -> tuple[float, ...]:
    """The largest sampled-loop norm of ``w -> z`` over ``points``, one per delay."""
    worst = [0.0] * len(delays)
    for m in points:
        held = zoh(m.A, np.hstack([m.B2, m.B1]), sample_time)
        for i, d in enumerate(delays):
            worst[i] = max(worst[i], discrete_hinf_norm(*sampled_closed_loop(m, output, K, sample_time, d,
                                                                              held=held)))
    return tuple(worst)
