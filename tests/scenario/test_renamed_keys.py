"""Settings renamed since a file was written still load, as their new names; naming both is refused."""

from __future__ import annotations

import pytest

from twin.errors import ParameterError
from twin.scenario import load_scenario
from twin.validation.budget import entry_value
from twin.validation.consistency import PairResidual, PairStatus


@pytest.mark.parametrize("section, old, new, value", [
    ("validation.thresholds", "consistency_gap_rad", "consistency_mismatch_rad", 0.0025),
    ("calibration", "period_tolerance", "sample_time_tolerance", 0.03),
])
def test_an_old_setting_name_loads_as_the_new_one(tmp_path, section, old, new, value):
    path = tmp_path / "old.toml"
    path.write_text(f"[{section}]\n{old} = {value}\n")
    table = load_scenario(path)
    for part in section.split("."):
        table = getattr(table, part)
    assert getattr(table, new) == value


def test_an_old_and_a_new_name_together_are_refused(tmp_path):
    path = tmp_path / "both.toml"
    path.write_text("[validation.thresholds]\nconsistency_gap_rad = 0.002\nconsistency_mismatch_rad = 0.003\n")
    with pytest.raises(ParameterError, match="validation.thresholds.consistency_gap_rad = 0.002: expected only "
                                             "one of consistency_gap_rad and consistency_mismatch_rad"):
        load_scenario(path)


def test_a_checkpointed_pair_with_the_old_keys_reads_back():
    old = {"controller": "hinf", "case": "vertex2", "status": "compared", "max_gap_rad": 1e-4,
           "rms_gap_rad": 5e-5, "twin_failure": None, "reduced_failure": None}
    pair = PairResidual.from_dict(old)
    assert (pair.status, pair.max_mismatch_rad, pair.rms_mismatch_rad) == (PairStatus.COMPARED, 1e-4, 5e-5)
    assert PairResidual.from_dict(pair.to_dict()) == pair


def test_a_checkpointed_budget_cell_with_the_old_key_reads_back():
    mismatch = {"rms_rad": 0.01, "max_rad": 0.02}
    ok = {"status": "ok", "cause": None}
    for key in ("gap", "mismatch"):
        results = {"all": {"hinf": {"vertex1": {"twin": ok, "reduced": {"reference": ok, key: mismatch}}}}}
        assert entry_value(results, "all", "hinf", "vertex1", "reduced") == {"mismatch": mismatch, "why": None}
