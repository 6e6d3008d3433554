"""The Warp backend: the runs of one call as the worlds of MuJoCo Warp models, on a GPU where there is one.

:func:`run_warp_batch` is :func:`twin.engine.batch.run_twin_batch` on MuJoCo
Warp (``mujoco_warp``, the optional ``gpu`` extra: ``pip install -e ".[gpu]"``).
Every simulation of a call is one *world*; the worlds of one model structure
share one ``mujoco_warp.Model`` whose per-sample numbers (inertias, the slack
hinge's range, belt stiffnesses, LuGre levels and what MuJoCo derives from
them) are its *batched fields*: ``put_model(..., batch_sizes=...)`` gives
those fields one row per world and each row is filled from that sample's own
compiled twin (:func:`twin.engine.batch.stripped_twin_model`, the CPU
backend's model). Which fields are batched is read off the compiled models:
every array that differs between them. A sample whose model differs in
anything that is not a batched field of ``mujoco_warp.Model`` (another size,
another value of a field MuJoCo Warp shares between worlds, a batched field
that is zero in one sample and not in another, which changes what
``put_model`` compiles) is a structure of its own, stepped as its own group,
as the sims of different mechanism effects are.

Each control period the law of every world is applied at once
(:class:`~controllers.runtime_batch.BatchController`, numpy on the host: the
law is small), its torques copied to the device, and every world stepped
``control_substeps`` times (one CUDA graph per group on a GPU). The rows are
those of the CPU backends (``t, theta_d, theta_l, omega_d, omega_l, tau`` at
the control instants) and so is a failure: a world whose state is not finite
or whose load angle runs away stops at that control sample, its later rows
``nan``, and the others go on. MuJoCo's bad-acceleration warning is MuJoCo
Warp's ``BADQACC`` overflow flag (:data:`FAILING`), read for every world at
every control sample, so a failure is located to its control period without
the CPU backend's replay. In single precision a run may diverge sooner than on
the CPU (the injected fault, ``K_L`` times 1e6, runs away after 3 ms here and
raises the CPU's warning after 0.14 s): the time is the backend's own.

MuJoCo Warp computes in single precision: ``tests/engine/test_warp_backend.py``
checks the load angle against the ``mujoco-batch`` backend, at the same
physics step and integrator, within the Monte Carlo's accuracy rule (1 % of
the mismatch threshold, :data:`twin.convergence.study.MC_ERROR_FRACTION`). The
device is CUDA where there is one, else Warp's CPU device (slow: about 3 ms
per world-step; the backend is for GPUs); :func:`device_name` names it.
Kernels compile once per machine (about 2 min on a CPU; cached by Warp).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco
import numpy as np
import warp as wp

wp.config.log_level = wp.LOG_ERROR  # no banner, no line per loaded module, no CUDA-less note: the commands report

import mujoco_warp as mjw  # noqa: E402 (after Warp's settings)

from controllers.runtime_batch import BatchController  # noqa: E402
from twin.engine.batch import (BatchRun, Failure, SimSpec, effects_per_sim, law_torque,  # noqa: E402
                               shared_loop, stripped_twin_model)
from twin.engine.loop import RUNAWAY_ANGLE, effects_label  # noqa: E402
from twin.errors import ParameterError  # noqa: E402
from twin.plant.physics import twin_ids  # noqa: E402
from twin.scenario import Effects, Scenario  # noqa: E402

#: Fields of ``mujoco_warp.Model`` that may hold one row per world (their spec's first dimension is ``*``).
BATCHED_FIELDS = frozenset(f.name for f in dataclasses.fields(mjw.Model)
                           if isinstance(f.type, wp.array) and tuple(getattr(f.type, "shape", ()))[:1] == ("*",))
#: The overflows of ``Data.overflow`` that end a world's run: MuJoCo's bad-acceleration warning (a non-finite or
#: huge ``qacc``) and more constraints than the world holds. (The solver's iteration limits are not failures:
#: MuJoCo's CPU step does not warn of them either.)
FAILING = {mjw.OverflowType.BADQACC: "Nan, Inf or huge value in qacc (MuJoCo Warp's BADQACC)",
           mjw.OverflowType.NEFC: "more constraints than njmax (MuJoCo Warp's NEFC overflow)"}
#: Arrays of ``mujoco.MjModel`` that MuJoCo Warp (4.1) neither has nor reads (``put_model`` included):
#: a sample's differing value there changes nothing it steps.
UNREAD_FIELDS = frozenset({"dof_M0"})


_FAILING_MASK = int(np.bitwise_or.reduce([int(flag) for flag in FAILING]))


def device() -> wp.context.Device:
    """Where the worlds run: CUDA when present, else Warp's CPU device."""
    return wp.get_preferred_device()


def device_name() -> str:
    """The device in words: ``cuda:0 (NVIDIA H100 80GB HBM3)``, ``cpu (CPU)``."""
    d = device()
    return f"{d.alias} ({d.name})"


def has_cuda() -> bool:
    """Whether a CUDA device is present (the backend's speed is a GPU's)."""
    return device().is_cuda


def _array_fields(model: mujoco.MjModel) -> tuple[str, ...]:
    return tuple(name for name in dir(model) if not name.startswith("_")
                 and isinstance(getattr(model, name, None), np.ndarray))


def _options(model: mujoco.MjModel) -> tuple:
    """Every physics option of ``model`` (MuJoCo Warp shares them between worlds), as comparable values."""
    return tuple((name, np.asarray(value).tobytes()) for name in dir(model.opt) if not name.startswith("_")
                 and not callable(value := getattr(model.opt, name)))


@dataclasses.dataclass(eq=False)
class _Structure:
    """The sims of one model structure: their positions in the call, their models, the batched fields."""

    effects: Effects
    index: list[int]
    models: list[mujoco.MjModel]
    batched: tuple[str, ...] = ()


def _structures(effects: Effects, index: Sequence[int], models: Sequence[mujoco.MjModel]) -> list[_Structure]:
    """``models`` split by structure (module docstring), each with the fields its worlds batch."""
    batched, shared = [], []
    for name in _array_fields(models[0]):
        arrays = [getattr(m, name) for m in models]
        same_shape, bits = all(a.shape == arrays[0].shape for a in arrays), arrays[0].tobytes()
        if same_shape and all(a.tobytes() == bits for a in arrays[1:]):
            continue  # the same bits in every model (nan included)
        if same_shape and name in BATCHED_FIELDS:
            batched.append(name)
        elif name not in UNREAD_FIELDS:
            shared.append(name)
    batched = tuple(batched)

    def key(m: mujoco.MjModel) -> tuple:
        return (tuple((getattr(m, n).shape, getattr(m, n).tobytes()) for n in shared),
                tuple((getattr(m, n) != 0).tobytes() for n in batched), _options(m))

    groups: dict[tuple, _Structure] = {}
    for i, m in zip(index, models):
        g = groups.setdefault(key(m), _Structure(effects=effects, index=[], models=[], batched=batched))
        g.index.append(i)
        g.models.append(m)
    return list(groups.values())


@dataclasses.dataclass(eq=False)
class _Worlds:
    """One structure's worlds on the device: the model, the data and how to step them one control period."""

    index: np.ndarray  # positions in the call's order
    model: object  # mujoco_warp.Model
    data: object  # mujoco_warp.Data
    ids: object  # TwinIds
    qpos0: np.ndarray
    substeps: int
    graph: object = None  # the captured control period (CUDA)

    def advance(self) -> None:
        if self.graph is not None:
            wp.capture_launch(self.graph)
            return
        for _ in range(self.substeps):
            mjw.step(self.model, self.data)


def _refused(err: Exception, effects: Effects) -> ParameterError:
    """One line: MuJoCo Warp's own words for what it does not run, with the effects that built the twin."""
    why = " ".join(str(err).split())
    return ParameterError("backend", "warp", f"a twin MuJoCo Warp {mjw.__version__} can step; with the effects "
                                             f"{effects_label(effects)} it refuses: {type(err).__name__}: {why} "
                                             "(--backend mujoco-batch runs it)")


def _worlds(s: _Structure, substeps: int) -> _Worlds:
    first, n = s.models[0], len(s.models)
    try:
        model = mjw.put_model(first, batch_sizes={name: n for name in s.batched} if n > 1 else None)
        for name in s.batched if n > 1 else ():
            getattr(model, name).assign(np.stack([getattr(m, name) for m in s.models]))
        model.opt.warn_overflow = 0  # no message printed from the device: the failures say it (FAILING)
        data = mjw.make_data(first, nworld=n)
    except NotImplementedError as err:  # a feature of this twin that MuJoCo Warp does not run
        raise _refused(err, s.effects) from None
    w = _Worlds(index=np.array(s.index), model=model, data=data, ids=twin_ids(first), qpos0=first.qpos0.copy(),
                substeps=substeps)
    if device().is_cuda:  # one control period as one graph: recorded, not run
        with wp.ScopedCapture() as capture:
            for _ in range(substeps):
                mjw.step(model, data)
        w.graph = capture.graph
    return w


def run_warp_batch(*, scenario: Scenario, sims: Sequence[SimSpec], effects: Effects | Sequence[Effects] | None = None,
                   nthread: int = 1) -> list[BatchRun]:
    """Every simulation of ``sims`` in closed loop on the twin, as MuJoCo Warp worlds (module docstring).

    The arguments are those of :func:`twin.engine.batch.run_twin_batch`
    (``nthread`` is not used: the device decides).

    Raises
    ------
    ParameterError
        Effects that do not share the loop; a twin MuJoCo Warp cannot step (the feature, in one line).
    """
    sims = list(sims)
    per_sim = effects_per_sim(scenario, sims, effects)
    loops, loop = shared_loop(scenario, per_sim)
    h = scenario.physics_timestep
    M = len(sims)
    with wp.ScopedDevice(device()):
        groups: list[_Worlds] = []
        for e in loops:
            index = [i for i, f in enumerate(per_sim) if f == e]
            compiled: dict[tuple, mujoco.MjModel] = {}  # one compile per plant: the designs of a sample share it
            for i in index:
                key = (sims[i].plant, sims[i].case)
                if key not in compiled:
                    compiled[key] = stripped_twin_model(plant=sims[i].plant, case=sims[i].case, effects=e,
                                                        physics_timestep=h, integrator=scenario.physics_integrator)
            models = [compiled[(sims[i].plant, sims[i].case)] for i in index]
            groups += [_worlds(s, loop.substeps) for s in _structures(e, index, models)]
        ctrl_law = BatchController.from_controllers([loops[e].controller(s.design) for s, e in zip(sims, per_sim)])
        r, res, n = scenario.reference, loop.encoder_resolution, loop.samples
        rec = np.empty((5, n + 1, M))
        failures: list[Failure | None] = [None] * M
        stopped = np.full(M, n + 1)  # first row not recorded
        active = np.ones(M, dtype=bool)
        reference = np.full(M, r)
        state = np.empty((4, M))  # theta_d, theta_l, omega_d, omega_l
        ctrl = [np.zeros((len(g.index), g.model.nu), dtype=np.float32) for g in groups]
        with np.errstate(all="ignore"):  # a failed world's law runs on with garbage, unread
            for k in range(n + 1):
                for g in groups:
                    qpos, qvel = g.data.qpos.numpy(), g.data.qvel.numpy()
                    state[0, g.index], state[1, g.index] = qpos[:, g.ids.qpos_drive], qpos[:, g.ids.qpos_load]
                    state[2, g.index], state[3, g.index] = qvel[:, g.ids.qvel_drive], qvel[:, g.ids.qvel_load]
                theta_d, theta_l, omega_d, omega_l = state
                suspect = active & ~(np.isfinite(state.sum(axis=0)) & (np.abs(theta_l - r) <= RUNAWAY_ANGLE))
                for i in np.flatnonzero(suspect):
                    if not all(math.isfinite(v) for v in state[:, i]):
                        failures[i] = Failure(k * loop.sample_time, "non-finite state")
                    else:
                        failures[i] = Failure(k * loop.sample_time,
                                              f"load angle {theta_l[i]:.4g} rad, more than {RUNAWAY_ANGLE} rad off")
                    stopped[i], active[i] = k, False
                for g in groups:
                    flags = g.data.overflow.numpy()
                    for local in np.flatnonzero(flags & _FAILING_MASK):
                        i = int(g.index[local])
                        if active[i]:
                            cause = next(text for flag, text in FAILING.items() if flags[local] & flag)
                            failures[i] = Failure(k * loop.sample_time, f"{cause}, raised in the control period "
                                                                        "ending at that time")
                            stopped[i], active[i], suspect[i] = k, False, True
                if suspect.any():
                    _park(groups, suspect)
                tau = law_torque(ctrl_law, res, reference, theta_d, theta_l, omega_d, omega_l)
                rec[0, k], rec[1, k], rec[2, k], rec[3, k], rec[4, k] = theta_d, theta_l, omega_d, omega_l, tau
                if k < n:
                    for g, c in zip(groups, ctrl):
                        c[:, g.ids.ctrl_motor] = np.where(active[g.index], tau[g.index], 0.0)
                        g.data.ctrl.assign(c)
                        g.advance()
        wp.synchronize()
    for i in np.flatnonzero(stopped <= n):
        rec[:, stopped[i]:, i] = np.nan
    t = np.arange(n + 1) * loop.sample_time
    return [BatchRun(label=s.label, t=t, theta_d=rec[0, :, i], theta_l=rec[1, :, i], omega_d=rec[2, :, i],
                     omega_l=rec[3, :, i], tau=rec[4, :, i], failure=failures[i])
            for i, s in enumerate(sims)]


def _park(groups: Sequence[_Worlds], failed: np.ndarray) -> None:
    """Put the worlds that just failed back at rest (``qpos0``, no velocity, no bristle deflection, no torque):
    their rows are done, and a world left non-finite would keep the solver iterating for every world."""
    for g in groups:
        rows = np.flatnonzero(failed[g.index])
        if not rows.size:
            continue
        for name, rest in (("qpos", g.qpos0), ("qvel", 0.0), ("act", 0.0), ("overflow", 0)):
            arr = getattr(g.data, name)
            if arr.shape[-1] == 0:
                continue
            host = arr.numpy().copy()
            host[rows] = rest
            arr.assign(host)
