"""The engine's open loop: the twin driven by a logged torque, read at the log's sample instants.

Row ``k`` of a log is the state at ``t_k = k T`` (``T`` the control period) and the torque held over
``[t_k, t_k + T)`` (the run-folder convention). :func:`rollout_angles` steps
one compiled twin per candidate with :func:`mujoco.rollout.rollout` (in C, on
a thread per core), the torque held for ``T / physics_timestep`` physics
steps, in chunks so that only the angles at the sample instants are kept:
a 12 s log at the 1e-4 s step is 120 000 physics steps, whose full state for
15 candidates would need 160 MB. The result equals a plain ``mj_step`` loop
to about 1e-13 rad (each chunk continues from the last one's full physical
state; only the constraint solver's warm start is not carried over).

The initial state is the log's start, at rest: both discs at their mean
reading over the log's leading zero-torque samples (plus half a count for
encoder readings, the middle of the interval a reading stands for), the
idler geared to the drive, the slack hinge where the load belt is relaxed
(inside the backlash), the bristles relaxed. Where in the backlash the machine
started, and the encoders' zeros, are not known from the readings: the
fit carries them as nuisance parameters (:mod:`twin.calibration.fit`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from twin.plant.builder import SLACK_JOINT
from twin.process.cores import cores
from twin.plant.physics import twin_ids

CHUNK_SAMPLES = 1000  # control samples per rollout call
_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def initial_state(model: mujoco.MjModel, *, transmission, theta_d: float, theta_l: float) -> np.ndarray:
    """The full physical state at rest at ``(theta_d, theta_l)`` (module docstring).

    ``model`` is a compiled twin (``TwinModel.model``); ``transmission`` its
    :class:`~twin.scenario.parameters.Transmission`. The idler (when it has a hinge) is
    geared to the drive, the slack hinge (when there is one) put where the load
    belt is relaxed, clipped to its backlash.
    """
    ids = twin_ids(model)
    d = mujoco.MjData(model)
    d.qpos[ids.qpos_drive] = theta_d
    d.qpos[ids.qpos_load] = theta_l
    if ids.qpos_idler >= 0:
        idler = theta_d / transmission.g_di
        d.qpos[ids.qpos_idler] = idler
        if ids.qpos_slack >= 0:
            lo, hi = model.jnt_range[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, SLACK_JOINT)]
            d.qpos[ids.qpos_slack] = min(max(transmission.g_il * theta_l - idler, lo), hi)
    mujoco.mj_forward(model, d)
    state = np.empty(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, d, state, _STATE)
    return state


def slack_drive_angle(model: mujoco.MjModel, *, transmission, theta_l: float, slack_fraction: float) -> float:
    """The drive angle at rest, belt relaxed, with the slack hinge at ``slack_fraction`` of its backlash half-width.

    ``slack_fraction`` in ``[-1, 1]`` (0: centred); without a slack hinge the drive is geared to the load.
    """
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, SLACK_JOINT)
    idler_backlash = float(model.jnt_range[jid][1]) if jid >= 0 else 0.0
    return transmission.g_di * (transmission.g_il * theta_l - slack_fraction * idler_backlash)


def rest_angles(theta_d, theta_l, tau) -> tuple[float, float]:
    """Mean readings over a log's leading samples at zero torque (the first sample if there are none)."""
    tau = np.asarray(tau)
    moving = np.flatnonzero(tau != 0.0)
    n = max(1, int(moving[0]) if moving.size else tau.size)
    return float(np.mean(theta_d[:n])), float(np.mean(theta_l[:n]))


def rollout_angles(models: list[mujoco.MjModel], *, initial_states: np.ndarray, tau: np.ndarray,
                   substeps: int, threads: int = 0) -> np.ndarray:
    """``(theta_d, theta_l)`` of every model at every sample instant, shape ``(len(models), n, 2)``.

    Parameters
    ----------
    models
        Compiled twins (``TwinModel.model``) of one structure (same effects), one per candidate.
    initial_states
        ``(len(models), nstate)`` or ``(nstate,)`` full physical states at ``t_0``.
    tau
        ``(n,)`` torque held over each sample period (N m); row 0 of the result
        is the initial state, row ``k`` the state after ``k`` periods.
    substeps
        Physics steps per sample period.
    threads
        Threads of the rollout (0: one per core).
    """
    ids = twin_ids(models[0])
    tau = np.asarray(tau, dtype=float)
    n = tau.size
    nthread = max(1, min(len(models), threads or cores()))
    datas = [mujoco.MjData(models[0]) for _ in range(nthread)]
    state = np.array(np.broadcast_to(initial_states, (len(models), np.shape(initial_states)[-1])), dtype=float)
    out = np.empty((len(models), n, 2))
    q = 1 + np.array([ids.qpos_drive, ids.qpos_load])  # FULLPHYSICS state: [time, qpos, ...]
    out[:, 0, :] = state[:, q]
    nu = models[0].nu
    for start in range(0, n - 1, CHUNK_SAMPLES):
        stop = min(start + CHUNK_SAMPLES, n - 1)
        control = np.zeros((1, (stop - start) * substeps, nu))
        control[0, :, ids.ctrl_motor] = np.repeat(tau[start:stop], substeps)
        states, _ = mj_rollout.rollout(models, datas, state, control)
        out[:, start + 1:stop + 1, :] = states[:, substeps - 1::substeps, :][:, :, q]
        state = states[:, -1, :]
    return out


def encoder_bias(resolution: float, quantized: bool) -> float:
    """Mean of reading minus true angle: ``-q / 2`` for an encoder reading, 0 for exact angles."""
    return -0.5 * resolution if quantized else 0.0


def quantization_floor(resolution: float) -> float:
    """RMS of an encoder's reading error about its mean, ``q / sqrt(12)`` (rad)."""
    return resolution / math.sqrt(12.0)
