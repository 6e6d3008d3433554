"""The ``statistics`` section from Monte Carlo records: counts, intervals and influence against the records."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from twin.scenario.validation_settings import StatisticsSettings
from twin.validation.figures import mismatch_png
from twin.validation.mismatch_statistics import INFLUENCE_PARAMETERS, dominant_parameter, mismatch_statistics
from twin.validation.sampling import SAMPLE_PARAMETERS

N = 200
THRESHOLD = 0.1


def _records():
    """Synthetic records: the max mismatch is 0.05 + 0.1 * backlash's uniform, the RMS a third of it; sample 3's
    twin diverged (no mismatch), sample 4 was unpredicted (no mismatch either)."""
    rng = np.random.default_rng(5)
    u = rng.uniform(size=(N, len(SAMPLE_PARAMETERS)))
    records = []
    for i in range(N):
        params = dict(zip(SAMPLE_PARAMETERS, map(float, u[i])))
        mx = 0.05 + 0.1 * params["backlash"]
        per = {"a": {"mismatch": None if i in (3, 4) else {"max_rad": mx, "rms_rad": mx / 3}},
               "b": {"mismatch": {"max_rad": 0.01 * (1 + params["K_L"]), "rms_rad": 0.004}}}
        records.append({"index": i, "parameters": params, "controllers": per})
    return records


@pytest.fixture
def doc():  # cheap: built for each test
    return mismatch_statistics(_records(), ["a", "b"], threshold=THRESHOLD, settings=StatisticsSettings(),
                               sampling="random")


def test_the_exceedances_count_the_unmeasured_samples_as_unbounded(doc):
    records = _records()
    above = sum(1 for r in records if r["controllers"]["a"]["mismatch"] is None
                or r["controllers"]["a"]["mismatch"]["max_rad"] > THRESHOLD)
    e = doc["controllers"]["a"]["max_rad"]["exceedance"]
    assert doc["controllers"]["a"]["max_rad"]["unmeasured"] == 2
    assert (e["exceedances"], e["samples"]) == (above, N)
    ci = stats.binomtest(above, N).proportion_ci(confidence_level=0.95, method="exact")
    assert (e["low"], e["high"]) == (ci.low, ci.high)
    assert doc["controllers"]["a"]["rms_rad"]["exceedance"]["exceedances"] == 2  # rms <= 0.05: only the unmeasured
    assert doc["controllers"]["b"]["max_rad"]["exceedance"]["exceedances"] == 0


def test_the_quantiles_are_order_statistics_with_their_ranks(doc):
    mismatches = [r["controllers"]["a"]["mismatch"] for r in _records()]
    values = sorted(math.inf if g is None else g["max_rad"] for g in mismatches)
    for q in doc["controllers"]["a"]["max_rad"]["quantiles"]:
        assert q["low"] == values[q["low_rank"] - 1] and q["coverage"] >= 0.95
        assert q["high"] is None or q["high"] == values[q["high_rank"] - 1]
    assert [q["q"] for q in doc["controllers"]["a"]["max_rad"]["quantiles"]] == [0.5, 0.95, 0.99]


def test_the_influence_names_the_driving_parameter(doc):
    a = doc["controllers"]["a"]["max_rad"]
    assert set(a["influence"]["parameters"]) == set(INFLUENCE_PARAMETERS)
    assert a["influence"]["samples"] == N - 2 and a["influence"]["bins"] == 10
    assert dominant_parameter(a) == "backlash" and a["influence"]["parameters"]["backlash"]["first_order"] > 0.95
    assert a["influence"]["parameters"]["backlash"]["spearman"] == pytest.approx(1.0)
    assert dominant_parameter(doc["controllers"]["b"]["max_rad"]) == "K_L"
    assert doc["controllers"]["b"]["rms_rad"]["influence"]["parameters"]["K_L"]["first_order"] is None  # constant


def test_the_figure_draws_with_the_statistics(doc):
    png = mismatch_png(_records(), ["a", "b"], limit=THRESHOLD, statistics=doc)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
