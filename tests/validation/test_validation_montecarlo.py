"""Monte Carlo: per-sample streams or Sobol' points, the same samples for every design, a forced divergence
recorded with its parameters, chunking-free results."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from twin.design.designs import design_all
from twin.scenario import Scenario
from twin.scenario.validation_settings import MonteCarloSettings, ValidationSettings
from scipy.stats import qmc

from twin.scenario.validation_settings import Sampling
from twin.validation.montecarlo import ChunkTask, chunk_sims, run_chunk, sample_key, summarize
from twin.validation.sampling import DIMENSIONS, SAMPLE_PARAMETERS, draw_sample, sample_stream

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("validation_montecarlo")

SETTINGS = MonteCarloSettings(samples=4, seed=11, backlash_pct=30.0, friction_pct=25.0, stiffness_pct=15.0,
                              fault_samples=(2,))
SCENARIO = dataclasses.replace(Scenario(duration=0.25), validation=ValidationSettings(monte_carlo=SETTINGS))
SOBOL = dataclasses.replace(SCENARIO, validation=ValidationSettings(
    monte_carlo=dataclasses.replace(SETTINGS, sampling="sobol")))


@pytest.fixture(scope="module")
def designs():
    return design_all(Scenario())


def test_a_sample_depends_on_seed_and_index_only():
    a = draw_sample(SCENARIO, 5)
    b = draw_sample(dataclasses.replace(SCENARIO, validation=ValidationSettings(
        monte_carlo=dataclasses.replace(SETTINGS, samples=1000))), 5)
    assert a.parameters() == b.parameters()
    assert a.parameters() != draw_sample(SCENARIO, 6).parameters()
    spawned = np.random.SeedSequence(SETTINGS.seed).spawn(8)[5]
    assert np.array_equal(np.random.default_rng(spawned).uniform(size=4),
                          sample_stream(SETTINGS.seed, 5).uniform(size=4))


def test_samples_stay_inside_their_ranges():
    p, box = SCENARIO.plant, SCENARIO.box
    for i in range(200):
        s = draw_sample(SCENARIO, i)
        if s.fault:
            continue
        q = s.parameters()
        assert box.contains(q["J_d_star"], q["J_l"])
        assert abs(q["backlash"] / p.backlash - 1) <= 0.30
        assert abs(q["K_L"] / p.K_L - 1) <= 0.15 and abs(q["K_drive_belt"] / p.K_drive_belt - 1) <= 0.15
        for disc, f in (("drive", p.lugre_drive), ("load", p.lugre_load)):
            ratio = q[f"coulomb_{disc}"] / f.coulomb
            assert abs(ratio - 1) <= 0.25 and q[f"static_{disc}"] / f.static == pytest.approx(ratio, rel=1e-12)
    assert set(draw_sample(SCENARIO, 0).parameters()) == set(SAMPLE_PARAMETERS)


def test_sobol_samples_are_the_scrambled_sequences_points_whatever_the_count():
    assert SOBOL.validation.monte_carlo.sampling is Sampling.SOBOL
    points = qmc.Sobol(d=DIMENSIONS, scramble=True, seed=SETTINGS.seed).random_base2(6)  # the first 64
    p, box = SOBOL.plant, SOBOL.box
    for i in (0, 1, 5, 17, 39):
        if i in SETTINGS.fault_samples:
            continue
        u, q = points[i], draw_sample(SOBOL, i).parameters()
        assert q["J_d_star"] == pytest.approx(box.J_d_star[0] + u[0] * (box.J_d_star[1] - box.J_d_star[0]), rel=1e-14)
        assert q["J_l"] == pytest.approx(box.J_l[0] + u[1] * (box.J_l[1] - box.J_l[0]), rel=1e-14)
        assert q["backlash"] / p.backlash == pytest.approx(1 + 0.30 * (2 * u[2] - 1), rel=1e-14)
        assert q["coulomb_load"] / p.lugre_load.coulomb == pytest.approx(1 + 0.25 * (2 * u[4] - 1), rel=1e-14)
        assert q["K_drive_belt"] / p.K_drive_belt == pytest.approx(1 + 0.15 * (2 * u[6] - 1), rel=1e-14)
    later = draw_sample(SOBOL, 39).parameters()  # drawn after a larger index: the same point
    draw_sample(SOBOL, 1000)
    assert draw_sample(SOBOL, 39).parameters() == later
    assert draw_sample(SOBOL, 5).parameters() != draw_sample(SCENARIO, 5).parameters()


def test_sobol_points_fill_the_cube_more_evenly_than_random_streams():
    # the balance that motivates them: at 64 = 2**6 points every dimension's mean is the cube's centre
    box = SCENARIO.box
    centre, half = sum(box.J_l) / 2, (box.J_l[1] - box.J_l[0]) / 2
    sobol = np.mean([draw_sample(SOBOL, i).case.J_l for i in range(64)])
    random = np.mean([draw_sample(SCENARIO, i).case.J_l for i in range(64)])
    assert abs(sobol - centre) / half < 1e-6  # measured 9e-10; random: 2.5e-3 here, 1 / sqrt(3 * 64) = 0.07 typical
    assert abs(sobol - centre) < abs(random - centre)


@pytest.mark.parametrize("scenario", [SCENARIO, SOBOL], ids=["random", "sobol"])
def test_every_design_sees_the_same_samples(designs, scenario):
    samples, sims = chunk_sims(scenario, designs, (4, 0, 3))
    assert len(sims) == len(samples) * len(designs)
    for j, s in enumerate(samples):
        mine = sims[j * len(designs):(j + 1) * len(designs)]
        assert [m.design.name for m in mine] == list(designs)
        assert all(m.plant == s.plant and m.case == s.case for m in mine)
        assert s.parameters() == draw_sample(scenario, s.index).parameters()  # whatever the designs


def test_the_fault_multiplies_the_belt_stiffness():
    clean = dataclasses.replace(SCENARIO, validation=ValidationSettings(
        monte_carlo=dataclasses.replace(SETTINGS, fault_samples=())))
    assert draw_sample(SCENARIO, 2).plant.K_L == draw_sample(clean, 2).plant.K_L * SETTINGS.fault_K_L_scale
    assert draw_sample(SCENARIO, 2).fault and not draw_sample(SCENARIO, 1).fault


def test_a_forced_divergence_is_reported_with_its_parameters_and_the_others_complete(designs):
    records = run_chunk(ChunkTask(scenario=SCENARIO, designs=designs, indices=(0, 1, 2, 3)))
    faulty = records[sample_key(2)]
    assert faulty["fault"] and faulty["parameters"]["K_L"] > 1e6
    for name in designs:
        twin = faulty["controllers"][name]["twin"]
        assert twin["status"] == "diverged" and "MuJoCo warning" in twin["cause"]
        assert faulty["controllers"][name]["mismatch"] is None
        for i in (0, 1, 3):
            other = records[sample_key(i)]["controllers"][name]
            assert other["twin"]["status"] != "diverged"
            assert other["twin"]["metrics"]["peak_torque_nm"] > 0
    summary = summarize([records[sample_key(i)] for i in range(4)], list(designs))
    listed = [f for f in summary["failures"] if f["sample"] == 2]
    assert {f["controller"] for f in listed} == set(designs)
    assert all(f["status"] == "diverged" and f["fault_injected"] and f["parameters"] == faulty["parameters"]
               for f in listed)
    for name in designs:
        assert summary["controllers"][name]["statuses"]["diverged"] == 1


def test_records_do_not_depend_on_the_chunking(designs):
    one = {n: d for n, d in designs.items() if n != "hinf"}
    together = run_chunk(ChunkTask(scenario=SCENARIO, designs=one, indices=(0, 1, 3)))
    apart = {**run_chunk(ChunkTask(scenario=SCENARIO, designs=one, indices=(3,))),
             **run_chunk(ChunkTask(scenario=SCENARIO, designs=one, indices=(0, 1)))}
    assert json.dumps(together, sort_keys=True) == json.dumps(apart, sort_keys=True)
