"""The Warp backend: parity with the CPU backend within the Monte Carlo's accuracy rule, on Warp's CPU device;
its model structures; and ``--backend`` refused by name where it is not installed.

The parity test compiles MuJoCo Warp's kernels on this machine's first run (about 2 min on a CPU, then
cached by Warp under ~/.cache/warp) and steps 4 worlds for 0.3 s at the Monte Carlo's step (about 3 ms a
world-step on the CPU device): one module-scoped call, the whole file on one xdist worker.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import twin.engine.backends as backends
from twin.cli import main
from twin.convergence.study import MC_ERROR_FRACTION
from twin.design.designs import design_one
from twin.engine.backends import run_batch
from twin.engine.batch import SimSpec, stripped_twin_model
from twin.errors import ParameterError
from twin.scenario import Scenario
from twin.validation.run import check_scenario, with_overrides
from twin.validation.sampling import draw_sample

pytestmark = pytest.mark.xdist_group("warp_backend")

SAMPLES = 3
SHORT = Scenario(duration=0.3)


def _mujoco_warp():
    return pytest.importorskip("mujoco_warp", reason='MuJoCo Warp is not installed (pip install -e ".[gpu]")')


@pytest.fixture(scope="module")
def runs():
    """Three Monte Carlo samples and one that diverges (K_L x 1e6), by hinf, at the Monte Carlo's step and
    integrator: on the mujoco-batch backend and on the warp backend (Warp's CPU device here)."""
    _mujoco_warp()
    sc = SHORT.monte_carlo_scenario()
    design = design_one(SHORT, "hinf")
    samples = [draw_sample(sc, i) for i in range(SAMPLES)]
    sims = [SimSpec(plant=s.plant, case=s.case, design=design, label=s.name) for s in samples]
    stiff = dataclasses.replace(samples[0].plant, K_L=samples[0].plant.K_L * 1e6)
    sims.append(SimSpec(plant=stiff, case=samples[0].case, design=design, label="stiff"))
    cpu = run_batch(scenario=sc, sims=sims, backend="mujoco-batch")
    try:
        warp = run_batch(scenario=sc, sims=sims, backend="warp")
    except Exception as err:  # noqa: BLE001 (Warp's compiler missing or failing: no parity to test here)
        if "compil" in str(err).lower() or type(err).__module__.startswith("warp"):
            pytest.skip(f"Warp cannot compile its kernels here: {type(err).__name__}: {err}")
        raise
    return sc, cpu, warp


def test_the_load_angle_matches_the_cpu_backend_within_the_monte_carlo_accuracy_rule(runs):
    """Same physics step and integrator: the load angle within 1 % of the mismatch threshold at every
    control instant (single precision and an encoder count flipped now and then, not the physics)."""
    sc, cpu, warp = runs
    limit = MC_ERROR_FRACTION * sc.validation.thresholds.mismatch_max_rad
    for a, b in zip(cpu[:SAMPLES], warp[:SAMPLES]):
        assert a.ok and b.ok and a.label == b.label
        np.testing.assert_array_equal(a.t, b.t)
        assert np.max(np.abs(a.theta_l - b.theta_l)) < limit, a.label
        assert np.max(np.abs(a.theta_d - b.theta_d)) < 10 * limit, a.label  # the drive: a belt ratio larger
        assert np.max(np.abs(a.theta_l)) > 0.05  # the step moved the load (a still load would match trivially)


def test_a_diverging_world_fails_at_its_time_and_the_others_carry_on(runs):
    """The injected fault fails on both backends (in single precision sooner: its own time, not the CPU's);
    its rows up to the failure kept, ``nan`` after; the other worlds complete (previous test: unchanged)."""
    sc, cpu, warp = runs
    a, b = cpu[SAMPLES], warp[SAMPLES]
    assert a.failure is not None and b.failure is not None
    assert (b.failure.cause == "non-finite state" or "rad off" in b.failure.cause
            or b.failure.cause.startswith("Nan, Inf or huge value in qacc"))
    k = int(round(b.failure.time / (b.t[1] - b.t[0])))
    assert 0 < k < len(b.t) and b.failure.time <= a.failure.time
    assert np.isfinite(b.theta_l[:k]).all() and np.isnan(b.theta_l[k:]).all()
    assert all(r.ok for r in warp[:SAMPLES])


def test_models_that_differ_in_values_are_one_structure_and_in_structure_are_split():
    """Sampled parameters are batched fields of one model; a value MuJoCo Warp shares between worlds, or a
    batched field zero in one sample only, makes another structure (another ``put_model``)."""
    _mujoco_warp()
    from twin.engine.warp_backend import BATCHED_FIELDS, _structures

    sc = SHORT.monte_carlo_scenario()
    drawn = [draw_sample(sc, i) for i in range(3)]
    models = [stripped_twin_model(plant=s.plant, case=s.case, effects=sc.effects,
                                  physics_timestep=sc.physics_timestep, integrator=sc.physics_integrator)
              for s in drawn]
    (one,) = _structures(sc.effects, [0, 1, 2], models)
    assert one.index == [0, 1, 2]
    assert {"body_inertia", "tendon_stiffness", "jnt_range"} <= set(one.batched) <= BATCHED_FIELDS
    assert "jnt_limited" not in BATCHED_FIELDS  # shared by every world of a model
    models[1].jnt_limited[:] = False  # the slack hinge without its stop
    models[2].tendon_stiffness[0] = 0.0  # a belt without stiffness: put_model compiles no spring there
    split = _structures(sc.effects, [0, 1, 2], models)
    assert sorted(s.index for s in split) == [[0], [1], [2]]


def test_backend_warp_without_the_package_is_exit_2_and_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(backends, "_BACKENDS", {k: v for k, v in backends._BACKENDS.items() if k != "warp"})
    monkeypatch.setattr(backends, "_MISSING", {"warp": backends.WARP_INSTALL})
    out = tmp_path / "out"
    assert main(["validate", "--backend", "warp", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "--backend = 'warp'" in err and 'pip install -e ".[gpu]"' in err
    assert not out.exists()


def test_a_bad_backend_is_refused_naming_backend(monkeypatch, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["validate", "--backend", "cuda", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--backend = 'cuda': expected one of mujoco-batch" in err
    assert not out.exists()
    scenario = with_overrides(Scenario(), backend="cuda")  # the scenario's own key, as a file would set it
    with pytest.raises(ParameterError, match=r"^validation\.monte_carlo\.backend = 'cuda': expected one of"):
        check_scenario(scenario)
    with pytest.raises(ParameterError, match="--backend = '': expected the name of an engine backend"):
        with_overrides(Scenario(), backend="")


def test_a_twin_mujoco_warp_cannot_step_is_refused_in_one_line(monkeypatch):
    """What ``put_model`` refuses (MuJoCo Warp's NotImplementedError) becomes one line naming ``backend``."""
    mjw = _mujoco_warp()

    def refuse(*args, **kwargs):
        raise NotImplementedError("['mjDYN_DCMOTOR'] not supported.\n(two lines)")

    monkeypatch.setattr(mjw, "put_model", refuse)
    sc = SHORT.monte_carlo_scenario()
    sims = [SimSpec(plant=sc.plant, case=sc.box.paper_case(), design=None, label="nominal")]  # refused first
    with pytest.raises(ParameterError) as err:
        run_batch(scenario=sc, sims=sims, backend="warp")
    text = str(err.value)
    assert text.startswith("backend = 'warp': expected a twin MuJoCo Warp") and "\n" not in text
    assert "NotImplementedError: ['mjDYN_DCMOTOR'] not supported. (two lines)" in text
