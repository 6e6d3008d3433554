"""A synthetic measured log: a twin of known parameters played the excitation, read by encoders.

The known twin (the "truth") is stepped by plain ``mj_step`` on
:class:`~twin.plant.physics.TwinPhysics` (not by the calibration's rollout), the
torque held over each control period; at each sample instant its exact
angles get Gaussian noise of ``noise_counts`` counts (standard deviation)
and are then read by the scenario's encoders (``floor(theta / q) q``). This
is what a calibration is tested against and what docs/calibration.md's example runs.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from twin.calibration.log import write_log_csv
from twin.calibration.parameters import _plant_value, with_plant_values
from twin.engine.rollout import initial_state
from twin.errors import require_nonnegative
from twin.plant.builder import build_scenario_twin
from twin.plant.encoders import quantize
from twin.plant.physics import TwinPhysics
from twin.scenario import Scenario


# A documented synthetic machine: each parameter ``calibrate`` fits by default moved from the prior by 10-30 %
# (static levels kept above the Coulomb levels), as docs/calibration.md's example and the bench use it.
MOVES = {"K_L": 1.2, "c_belt": 0.75, "backlash": 1.25, "c_d": 1.15, "c_l": 0.85,
         "lugre_drive.coulomb": 1.2, "lugre_drive.static": 1.3, "lugre_drive.stribeck_velocity": 1.25,
         "lugre_load.coulomb": 0.8, "lugre_load.static": 0.85, "lugre_load.stribeck_velocity": 0.8}


def moved_scenario(scenario: Scenario, moves: dict[str, float]) -> Scenario:
    """``scenario`` with each plant parameter of ``moves`` multiplied by its factor."""
    values = {name: _plant_value(scenario.plant, name) * factor for name, factor in moves.items()}
    return dataclasses.replace(scenario, plant=with_plant_values(scenario.plant, values))


def synthetic_log(truth: Scenario, tau, *, case: str | None = None, noise_counts: float = 0.3,
                  seed: int = 0, out: str | Path | None = None) -> dict[str, np.ndarray]:
    """Columns ``t, tau, theta_d, theta_l`` of ``truth`` driven open-loop by ``tau``.

    Parameters
    ----------
    truth
        The scenario whose twin stands for the machine.
    tau
        Torque per control period (N m), e.g. :func:`twin.calibration.excitation.excitation_profile` ``.tau``.
    case
        Inertia case of ``truth``'s box the machine is at (default: the paper's case).
    noise_counts
        Standard deviation of the angle noise before the encoder reads it (counts).
    seed
        Seed of the noise.
    out
        When given, the log is also written there (minimal CSV format).
    """
    require_nonnegative("noise_counts", noise_counts)
    tau = np.asarray(tau, dtype=float)
    twin = build_scenario_twin(truth, truth.box.paper_case().name if case is None else case, scene=False)
    physics = TwinPhysics.from_twin(twin)
    m, d, ids = physics.mj_model, physics.mj_data, physics.ids
    start = initial_state(m, transmission=truth.plant.transmission, theta_d=0.0, theta_l=0.0)
    mujoco.mj_setState(m, d, start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    substeps = truth.control_substeps
    exact = np.empty((tau.size, 2))
    for k, u in enumerate(tau.tolist()):
        exact[k] = d.qpos[ids.qpos_drive], d.qpos[ids.qpos_load]
        d.ctrl[ids.ctrl_motor] = u
        mujoco.mj_step(m, d, nstep=substeps)
    q = truth.plant.encoder_resolution
    rng = np.random.default_rng(seed)
    read = quantize(exact + rng.normal(0.0, noise_counts * q, exact.shape), q)
    columns = {"t": np.arange(tau.size) * truth.control_period, "tau": tau,
               "theta_d": read[:, 0], "theta_l": read[:, 1]}
    if out is not None:
        write_log_csv(out, **columns)
    return columns
