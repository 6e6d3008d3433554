"""The fit is deterministic: the same log gives the same bits, in one process and on any thread count.

``mujoco.rollout`` steps the candidates on a pool of threads, each reusing one ``MjData`` for whichever
candidates it is handed; it zeroes the constraint solver's warm start at the start of every candidate's
rollout (``initial_warmstart`` not given), so what a thread ran before cannot leak into the next one.
These tests hold that: the rollouts of the same candidates in another order, batch or thread count, and
the whole fit run twice and on one thread, agree bit for bit.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from twin.calibration import synthetic
from twin.calibration.excitation import excitation_profile
from twin.engine.rollout import initial_state, rollout_angles
from twin.plant.builder import build_scenario_twin
from twin.scenario import scenario_from_dict

pytestmark = pytest.mark.xdist_group("determinism")

PRIOR = """
name = "determinism-test"
physics_timestep = 0.00025

[excitation]
duration = 0.7
ramp_fraction = 0.5
step_fraction = 0.3

[calibration]
min_samples = 500
"""
MOVES = {"K_L": 1.2, "lugre_load.coulomb": 0.8}


@pytest.fixture(scope="module")
def prior():
    return scenario_from_dict(tomllib.loads(PRIOR))


@pytest.fixture(scope="module")
def profile(prior):
    return excitation_profile(prior.excitation, sample_time=prior.control_period, torque_limit=prior.plant.torque_limit)


def test_the_rollout_is_the_same_bits_in_any_order_batch_and_thread_count(prior, profile):
    scenarios = [synthetic.moved_scenario(prior, {"K_L": f, "backlash": 2.0 - f}) for f in (0.8, 1.0, 1.25)]
    models = [build_scenario_twin(s, "vertex1", scene=False).model for s in scenarios]
    tr = prior.plant.transmission
    starts = np.stack([initial_state(m, transmission=tr, theta_d=0.0, theta_l=0.0) for m in models])
    run = dict(tau=profile.tau, substeps=prior.control_substeps)
    ref = rollout_angles(models, initial_states=starts, threads=1, **run)
    assert np.ptp(ref[:, -1, 1]) > 0  # the candidates differ, so a mix-up would show
    for threads in (2, 3):
        assert np.array_equal(rollout_angles(models, initial_states=starts, threads=threads, **run), ref)
    assert np.array_equal(rollout_angles(models[::-1], initial_states=starts[::-1], threads=2, **run), ref[::-1])
    assert np.array_equal(rollout_angles(models[1:2], initial_states=starts[1:2], threads=1, **run), ref[1:2])


def test_the_fit_is_the_same_bits_twice_and_on_one_thread(prior, profile, tmp_path, monkeypatch):
    from twin.calibration import fit as fit_module
    from twin.calibration.log import read_log

    truth = synthetic.moved_scenario(prior, MOVES)
    synthetic.synthetic_log(truth, profile.tau, noise_counts=0.5, seed=3, out=tmp_path / "log.csv")
    log = read_log(tmp_path / "log.csv", scenario=prior)

    def bits(fit):
        return [fit.x, fit.values, fit.half_widths, fit.offsets, fit.predicted_fit,
                np.array([fit.convergence.chi2, fit.iterations, fit.polish_steps, fit.residual_evaluations])]

    first = bits(fit_module.fit_log(prior, log, names=list(MOVES)))
    second = bits(fit_module.fit_log(prior, log, names=list(MOVES)))
    rollout = fit_module.rollout_angles
    monkeypatch.setattr(fit_module, "rollout_angles", lambda *a, **k: rollout(*a, **{**k, "threads": 1}))
    one_thread = bits(fit_module.fit_log(prior, log, names=list(MOVES)))
    for a, b, c in zip(first, second, one_thread):
        assert np.array_equal(a, b) and np.array_equal(a, c)
