"""The reduced model's prediction for many plants at once: the linear model, stepped exactly.

The prediction a control engineer designs with is the reduced *linear* model
(dead zone and LuGre off: ``ReducedOptions(dead_zone=False, lugre="off")``)
driven by the runtime controller, either under the ideal loop of
:meth:`~twin.scenario.Effects.none` (controller at every physics step, exact
velocities, no saturation) or under the loop the twin runs with (sampling,
saturation, quantization). The torque is held over each control period
``T``, so the zero-order-hold discretization ``x+ = Phi x + Gamma u``
(``[[Phi, Gamma], [0, 1]] = expm([[A, B2], [0, 0]] T)``) is the model's exact
flow, where :class:`twin.reduced.simulator.ReducedSimulator` integrates the same
ODE by RK4 (6e-13 rad apart over 1 s, its docstring).

:func:`predict_batch` steps ``M`` such plants with numpy and one
:class:`~controllers.runtime_batch.BatchController`. When the loop is linear
(no saturation, no quantization, no LuGre observer) the plant and the
controller together are one affine map per simulation after the
controller's start-up sample, probed from the controller's own update
(:meth:`BatchController.linear_update
<controllers.runtime_batch.BatchController.linear_update>`) and raised to
the number of periods between two recorded rows: 5000 matrix products for
a 5 s run recorded at 1 ms instead of 50000 controller updates.
``tests/engine/test_engine_backends.py`` checks it against
:func:`~twin.engine.scalar.run_closed_loop` on the reduced plant.

``K_L_scale`` is :attr:`twin.scenario.validation_settings.ValidationSettings.reduced_K_L_scale`:
the reduced model's belt stiffness relative to the twin's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from controllers.certificate import zoh as lti_zoh
from controllers.runtime_batch import MEMORY_SIZE, BatchController
from twin.errors import ParameterError
from twin.plant.encoders import quantize_angles
from twin.reduced.model import design_model
from twin.engine.loop import RUNAWAY_ANGLE, LoopSettings
from twin.scenario import Effects, Scenario
from twin.scenario.parameters import PlantParams
from twin.engine.batch import BatchRun, Failure, SimSpec


#: Rows of an affine (linear-loop) prediction computed from one state (:func:`_affine`).
BLOCK = 64


def reduced_plant(plant: PlantParams, K_L_scale: float) -> PlantParams:
    """The reduced model's parameters: ``plant`` with its ``K_L`` times ``K_L_scale``."""
    return plant if K_L_scale == 1.0 else replace(plant, K_L=plant.K_L * K_L_scale)


def zoh(plant: PlantParams, case, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of the 4-state linear reduced model held over ``h`` (exact;
    :func:`controllers.certificate.zoh`, the one zero-order hold)."""
    m = design_model(plant, case.J_d_star, case.J_l, friction_states=False)
    Phi, Gamma = lti_zoh(m.A, m.B2, h)
    return Phi, Gamma[:, 0]


def closed_loop_map(law: BatchController, Phi: np.ndarray, Gamma: np.ndarray,
                    reference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ideal loop as one affine map per simulation, probed from the controller's own update.

    With ``w_k = [x_k, m_{k-1}]`` (plant state at sample ``k``, controller
    memory after sample ``k - 1``), one control period of the plant
    (``Phi``, ``Gamma``) under the law is ``w_{k+1} = F w_k + c`` and the
    torque held over it ``u_k = g . w_k + d``.

    Returns
    -------
    F, c, g, d
        Shapes ``(M, 12, 12)``, ``(M, 12)``, ``(M, 12)``, ``(M,)``.
    """
    if not law.linear:
        raise ValueError("closed_loop_map needs laws without a LuGre bristle observer")
    M, n = law.size, 4 + MEMORY_SIZE

    def apply(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, memory = w[:, :4], w[:, 4:].T
        new_memory, u = law.linear_update(memory, x[:, 0], x[:, 1], reference, x[:, 2], x[:, 3])
        x_new = np.einsum("mij,mj->mi", Phi, x) + Gamma * u[:, None]
        return np.concatenate([x_new, new_memory.T], axis=1), u

    c, d = apply(np.zeros((M, n)))
    F, g = np.zeros((M, n, n)), np.zeros((M, n))
    for j in range(n):
        w = np.zeros((M, n))
        w[:, j] = 1.0
        wj, uj = apply(w)
        F[:, :, j], g[:, j] = wj - c, uj - d
    return F, c, g, d


def predict_batch(*, scenario: Scenario, sims: Sequence[SimSpec], K_L_scale: float = 1.0,
                  effects: Effects | None = None, record_every: int = 1) -> list[BatchRun]:
    """The linear reduced model's closed-loop response for every simulation of ``sims``.

    The controller runs under the loop of ``effects`` (its loop effects:
    sampling, saturation, quantization; the ideal loop of
    :meth:`Effects.none() <twin.scenario.Effects.none>` by default) and the
    plant is stepped exactly over each control period ``T`` (``Phi_T``,
    ``Gamma_T``). When the loop is linear (no saturation, no quantization, no
    LuGre observer) the first sample runs the controller from rest and from
    then on the loop is the affine map of :func:`closed_loop_map`, raised to
    the ``record_every``-th power between two recorded rows; otherwise the
    controller is stepped at every sample (its LuGre observer in numpy:
    ``exact_observer=False``).

    Parameters
    ----------
    scenario
        Reference, duration, physics step and control period.
    sims
        Plants, cases and controllers (:class:`~twin.engine.batch.SimSpec`).
    K_L_scale
        The reduced model's ``K_L`` relative to each sim's plant.
    effects
        Whose loop effects set the loop (its mechanism effects are the twin's
        and play no part here).
    record_every
        Control samples between two recorded rows.

    Returns
    -------
    list of BatchRun
        Rows at ``t = j * record_every * T``, the same instants as a twin run
        under the same loop when ``record_every = 1``. A run whose load angle
        leaves the physical range (checked at the recorded rows) stops with
        its :class:`~twin.engine.batch.Failure`.
    """
    sims = list(sims)
    if not sims:
        raise ParameterError("sims", sims, "at least one simulation")
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise ParameterError("record_every", record_every, "a whole number of control samples >= 1")
    loop = LoopSettings.from_scenario(scenario, Effects.none() if effects is None else effects)
    T, n = loop.sample_time, loop.samples
    if n % record_every:
        raise ParameterError("record_every", record_every, f"a divisor of the {n} control samples of the run")
    rows = n // record_every + 1
    pairs = [zoh(reduced_plant(s.plant, K_L_scale), s.case, T) for s in sims]
    Phi = np.array([p for p, _ in pairs])
    Gamma = np.array([g for _, g in pairs])
    controllers = [loop.controller(s.design) for s in sims]
    r = scenario.reference
    rec = np.full((5, rows, len(sims)), np.nan)
    failures: list[Failure | None] = [None] * len(sims)
    affine_loop = loop.torque_limit is None and loop.encoder_resolution is None
    linear = np.array([affine_loop and c.bristle_friction is None for c in controllers])
    for group, linear_group in ((np.flatnonzero(linear), True), (np.flatnonzero(~linear), False)):
        if group.size:
            law = BatchController.from_controllers([controllers[i] for i in group], exact_observer=False)
            run = _affine if linear_group else _stepwise
            rec[:, :, group], part = run(law, Phi[group], Gamma[group], r, samples=n, stride=record_every,
                                         T=T, resolution=loop.encoder_resolution)
            for i, f in zip(group, part):
                failures[i] = f
    t = np.arange(rows) * (record_every * T)
    return [BatchRun(label=s.label, t=t, theta_d=rec[0, :, i], theta_l=rec[1, :, i], omega_d=rec[2, :, i],
                     omega_l=rec[3, :, i], tau=rec[4, :, i], failure=failures[i])
            for i, s in enumerate(sims)]


def _check(x: np.ndarray, active: np.ndarray, failures: list, r: float, time: float) -> None:
    """The scalar loop's divergence checks on the plant states ``x`` (M, 4) of the active runs."""
    bad = active & ~(np.isfinite(x).all(axis=1) & (np.abs(x[:, 1] - r) <= RUNAWAY_ANGLE))
    if not bad.any():
        return
    for i in np.flatnonzero(bad):
        cause = ("non-finite state" if not np.isfinite(x[i]).all()
                 else f"load angle {x[i, 1]:.4g} rad, more than {RUNAWAY_ANGLE} rad off")
        failures[i], active[i] = Failure(time, cause), False


def _stepwise(law: BatchController, Phi, Gamma, r: float, *, samples: int, stride: int, T: float,
              resolution: float | None):
    """The controller at every sample and the plant's exact step over each period (a nonlinear loop)."""
    M = law.size
    reference = np.full(M, r)
    rec = np.full((5, samples // stride + 1, M), np.nan)
    failures: list[Failure | None] = [None] * M
    active = np.ones(M, dtype=bool)
    x = np.zeros((M, 4))
    with np.errstate(all="ignore"):
        for k in range(samples + 1):
            if resolution is None:
                u = law.step(x[:, 0], x[:, 1], reference, x[:, 2], x[:, 3])
            else:
                u = law.step(quantize_angles(x[:, 0], resolution), quantize_angles(x[:, 1], resolution), reference)
            if k % stride == 0:  # checked at the recorded rows only
                _check(x, active, failures, r, k * T)
                rec[:4, k // stride, :] = x.T
                rec[4, k // stride, :] = u
            if k < samples:
                x = np.einsum("mij,mj->mi", Phi, x) + Gamma * u[:, None]
    _blank_after_failures(rec, failures, stride * T)
    return rec, failures


def _blank_after_failures(rec: np.ndarray, failures, row_time: float) -> None:
    """``nan`` in every row of a failed run from its failure on."""
    for i, f in enumerate(failures):
        if f is not None:
            rec[:, int(round(f.time / row_time)):, i] = np.nan


def _affine(law: BatchController, Phi, Gamma, r: float, *, samples: int, stride: int, T: float,
            resolution: float | None):
    """The start-up sample, then ``stride`` samples at a time by the loop's affine map."""
    assert resolution is None  # quantization is not linear
    M = law.size
    rows = samples // stride + 1
    reference = np.full(M, r)
    F, c, g, d = closed_loop_map(law, Phi, Gamma, reference)
    # stride steps at once: w+ = F^s w + (F^{s-1} + ... + 1) c
    Fs, cs = np.broadcast_to(np.eye(F.shape[1]), F.shape).copy(), np.zeros_like(c)
    for _ in range(stride):
        Fs, cs = np.einsum("mij,mjk->mik", F, Fs), np.einsum("mij,mj->mi", F, cs) + c
    zero = np.zeros(M)
    u0 = law.step(zero, zero, reference, zero, zero)  # k = 0: the start-up from rest
    w = np.concatenate([(Gamma * u0[:, None]), law.memory.T], axis=1)  # w_1
    for _ in range(stride - 1):  # w_stride
        w = np.einsum("mij,mj->mi", F, w) + c
    rec = np.full((5, rows, M), np.nan)
    rec[:, 0, :] = 0.0
    rec[4, 0, :] = u0
    failures: list[Failure | None] = [None] * M
    active = np.ones(M, dtype=bool)
    # BLOCK rows at a time from the block's first: w_{j+b} = P_b w_j + Q_b (P_b = Fs^b, Q_b its sum of cs)
    P, Q = np.empty((M, BLOCK + 1, *F.shape[1:])), np.empty((M, BLOCK + 1, F.shape[1]))
    P[:, 0], Q[:, 0] = np.eye(F.shape[1]), 0.0
    for b in range(BLOCK):
        P[:, b + 1] = np.einsum("mij,mjk->mik", Fs, P[:, b])
        Q[:, b + 1] = np.einsum("mij,mj->mi", Fs, Q[:, b]) + cs
    with np.errstate(all="ignore"):
        for j in range(1, rows, BLOCK):
            size = min(BLOCK, rows - j)
            W = np.einsum("mbij,mj->mbi", P[:, :size], w) + Q[:, :size]  # rows j .. j + size - 1
            X = W[:, :, :4]
            bad = ~(np.isfinite(X).all(axis=2) & (np.abs(X[:, :, 1] - r) <= RUNAWAY_ANGLE))
            if (bad & active[:, None]).any():  # the first bad row of each run, as row by row
                for b in range(size):
                    _check(X[:, b], active, failures, r, (j + b) * stride * T)
            rec[:4, j:j + size, :] = X.transpose(2, 1, 0)
            rec[4, j:j + size, :] = (np.einsum("mi,mbi->mb", g, W) + d[:, None]).T
            w = np.einsum("mij,mj->mi", P[:, size], w) + Q[:, size]
    _blank_after_failures(rec, failures, stride * T)
    return rec, failures
