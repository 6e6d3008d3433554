"""Thresholds: the validation section round-trips through TOML; verdicts and the exit code."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from twin.errors import ParameterError
from twin.scenario import Scenario, load_scenario, save_scenario
from twin.scenario.validation_settings import (MonteCarloSettings, QuestionSettings, Sampling, StatisticsSettings,
                                               Thresholds, ValidationSettings)
from twin.validation.consistency import ConsistencyResult, LinearizationResidual, PairResidual, PairStatus
from twin.validation.thresholds import (consistency_verdicts, exit_code, failure_verdicts,
                                        mismatch_verdicts)


def test_the_validation_section_round_trips_through_toml(tmp_path):
    settings = ValidationSettings(reduced_K_L_scale=1.05,
                                  thresholds=Thresholds(mismatch_max_rad=0.2, failed_fraction=0.1),
                                  monte_carlo=MonteCarloSettings(samples=7, seed=9, fault_samples=(4, 1),
                                                                 sampling="sobol"),
                                  statistics=StatisticsSettings(confidence=0.9, quantiles=(0.99, 0.5),
                                                                sensitivity_bins=4),
                                  question=QuestionSettings(stop_when_decided=True, metric="rms_rad",
                                                            exceedance_limit=0.05, batch_samples=64, max_samples=512))
    scenario = dataclasses.replace(Scenario(), validation=settings)
    save_scenario(scenario, tmp_path / "s.toml")
    text = (tmp_path / "s.toml").read_text()
    assert "[validation.monte_carlo]" in text and 'sampling = "sobol"' in text and "[validation.statistics]" in text
    back = load_scenario(tmp_path / "s.toml")
    assert back == scenario and back.validation.monte_carlo.fault_samples == (1, 4)
    assert back.validation.monte_carlo.sampling is Sampling.SOBOL
    assert back.validation.statistics.quantiles == (0.5, 0.99)


@pytest.mark.parametrize("make, name, expected", [
    (lambda: MonteCarloSettings(sampling="halton"), "sampling", "one of random, sobol"),
    (lambda: StatisticsSettings(confidence=1.0), "confidence", "a probability in (0, 1)"),
    (lambda: StatisticsSettings(quantiles=(0.5, 1.2)), "quantiles[1]", "a probability in (0, 1)"),
    (lambda: StatisticsSettings(quantiles=()), "quantiles", "a non-empty list"),
    (lambda: StatisticsSettings(sensitivity_bins=1), "sensitivity_bins", "a whole number >= 2"),
    (lambda: QuestionSettings(metric="mean_rad"), "metric", "one of max_rad, rms_rad"),
    (lambda: QuestionSettings(exceedance_limit=0.0), "exceedance_limit", "a probability in (0, 1)"),
    (lambda: QuestionSettings(stop_when_decided=1), "stop_when_decided", "true or false"),
])
def test_bad_sampling_and_statistics_settings_are_refused_naming_the_setting(make, name, expected):
    with pytest.raises(ParameterError, match=re.escape(expected)) as info:
        make()
    assert info.value.name == name


def test_a_bad_statistics_setting_in_toml_names_its_section(tmp_path):
    (tmp_path / "s.toml").write_text("[validation.statistics]\nconfidence = 95\n")
    with pytest.raises(ParameterError) as info:
        load_scenario(tmp_path / "s.toml")
    assert info.value.name == "validation.statistics.confidence" and info.value.value == 95


@pytest.mark.parametrize("field, value, expected", [
    ("failed_fraction", 1.5, "a fraction in [0, 1]"),
    ("mismatch_max_rad", 0.0, "a finite number > 0"),
])
def test_bad_thresholds_are_refused(field, value, expected):
    with pytest.raises(ParameterError, match=re.escape(expected)):
        Thresholds(**{field: value})


def _pair(gap, status=PairStatus.COMPARED, controller="c", case="nominal"):
    return PairResidual(controller=controller, case=case, status=status, max_mismatch_rad=gap, rms_mismatch_rad=gap,
                        twin_failure=None, reduced_failure=None if status is PairStatus.COMPARED else "x")


def _consistency(lin, pairs):
    return ConsistencyResult(linearization=(LinearizationResidual("nominal", lin, lin, lin),),
                             closed_loop=tuple(pairs), linearization_tolerance=0.01, mismatch_tolerance=1e-3)


def test_consistency_verdicts_hold_below_and_fail_above_their_tolerances():
    th = Thresholds()
    ok = consistency_verdicts(_consistency(5e-4, [_pair(1.5e-4)]), th)
    assert [v.holds for v in ok] == [True, True] and exit_code(ok) == 0
    assert exit_code(consistency_verdicts(_consistency(0.011, [_pair(1.5e-4)]), th)) == 1
    assert exit_code(consistency_verdicts(_consistency(5e-4, [_pair(1.1e-3)]), th)) == 1
    one = consistency_verdicts(_consistency(5e-4, [_pair(1e-4), _pair(None, PairStatus.ONE_DIVERGED)]), th)
    assert not one[1].holds and "only one plant diverged" in one[1].detail


def test_a_controller_whose_every_pair_is_not_comparable_is_not_run_for_it():
    """Both plants diverged at every case of ``h``: its consistency did not run, said so, never a smaller count."""
    th = Thresholds()
    pairs = [_pair(1e-4, controller="c", case=k) for k in ("v1", "v2")]
    pairs += [_pair(None, PairStatus.NOT_COMPARABLE, controller="h", case=k) for k in ("v1", "v2")]
    verdicts = consistency_verdicts(_consistency(5e-4, pairs), th)
    assert [(v.subject, v.holds) for v in verdicts[1:]] == [("all", True), ("h", None)]
    assert "over 2 of 4 controller x case pairs, those compared (c)" in verdicts[1].detail
    assert "not comparable (both plants diverged): h at v1, h at v2" in verdicts[1].detail
    assert verdicts[2].outcome == "not run" and verdicts[2].detail == (
        "not run: no pair of h comparable, both plants diverged at v1, v2")
    assert exit_code(verdicts) == 0  # not run does not fail
    # one comparable pair of h: it ran for h (its other pair named), no verdict of its own
    pairs[2] = _pair(2e-4, controller="h", case="v1")
    verdicts = consistency_verdicts(_consistency(5e-4, pairs), th)
    assert [(v.subject, v.holds) for v in verdicts[1:]] == [("all", True)]
    assert "not comparable (both plants diverged): h at v2" in verdicts[1].detail
    # nothing comparable at all: the check fails (no controller stabilizes the pair)
    none = [_pair(None, PairStatus.NOT_COMPARABLE, controller="h", case="v1")]
    assert consistency_verdicts(_consistency(5e-4, none), th)[1].holds is False


def _record(status, mismatch):
    return {"index": 0, "fault": False, "parameters": {},
            "controllers": {"c": {"twin": {"status": status, "cause": None, "metrics": None},
                                  "reference": {"status": "ok"},
                                  "mismatch": None if mismatch is None else {"max_rad": mismatch}}}}


def _budget(max_rad):
    return {"entries": [{"name": "all_same_loop",
                         "results": {"c": {"nominal": {"on": {"max_rad": max_rad}, "twin_status": "ok"}}}}]}


def test_mismatch_and_failure_verdicts():
    th = Thresholds(mismatch_max_rad=0.1, failed_fraction=0.25)
    records = [_record("ok", 0.05), _record("ok", 0.07), _record("diverged", None), _record("ok", 0.02)]
    [m] = mismatch_verdicts(budget=_budget(0.06), records=records, controllers=["c"], thresholds=th)
    assert m.holds and m.value == 0.07  # the diverged sample has no mismatch; it is a failure
    [f] = failure_verdicts({"controllers": {"c": {"failed_fraction": 0.25, "failed": 1, "samples": 4,
                                                   "statuses": {"ok": 3, "diverged": 1}}}}, ["c"], th)
    assert f.holds and exit_code([m, f]) == 0
    [m] = mismatch_verdicts(budget=_budget(0.06), records=records + [_record("ok", None)], controllers=["c"],
                            thresholds=th)
    assert not m.holds and math.isinf(m.value) and m.to_dict()["unbounded"]  # a twin run nothing predicts
    [f] = failure_verdicts({"controllers": {"c": {"failed_fraction": 0.5, "failed": 2, "samples": 4,
                                                   "statuses": {"ok": 2, "diverged": 2}}}}, ["c"], th)
    assert not f.holds and exit_code([f]) == 1
