"""Bounded inputs and the messages a person reads: each refusal is one line, exit 2, before any work.

Every refusal here happens before a design or a run is made (the tests take milliseconds): the
excitation's length bounded like every run, ``--workers`` bounded by the usable cores, a folder
no file can be written in, one prefix per setting, values as a person writes them, a byte-order
mark accepted in a log and a scenario file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from support.folders import read_only_folder
from twin.cli import main
from twin.errors import ParameterError, qualified, written
from twin.process.cores import WORKERS_PER_CORE, cores, max_workers, worker_count
from twin.scenario import load_scenario
from twin.scenario.scenario import MAX_RUN_STEPS, check_run_length


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


# ------------------------------------------------------------------ the excitation: bounded like every run


@pytest.mark.parametrize("duration", ["1e9", "150", "100.01"])
def test_an_excitation_longer_than_any_run_is_refused_naming_the_flag_and_the_bound(duration, isolated, capsys):
    _, cwd = isolated
    assert main(["excite", "--out", "ex", "--duration", duration]) == 2
    err = _one_line(capsys)
    assert err.startswith(f"belt-twin excite: error: --duration = {float(duration)!r}: expected at most "
                          f"{MAX_RUN_STEPS} physics steps of 0.0001 s per run (duration <= 100 s)"), err
    assert list(cwd.iterdir()) == []  # nothing written (the 7 TiB array was never asked for)


def test_an_excitation_longer_than_any_run_in_the_scenario_file_is_refused_under_its_key(isolated, capsys):
    _, cwd = isolated
    (cwd / "s.toml").write_text("[excitation]\nduration = 1e7\n")
    assert main(["excite", "--scenario", "s.toml", "--out", "ex"]) == 2
    assert "error: excitation.duration = 10000000.0: expected at most 1000000 physics steps" in _one_line(capsys)
    assert sorted(p.name for p in cwd.iterdir()) == ["s.toml"]


def test_the_run_bound_is_one_constant_for_runs_and_the_excitation():
    check_run_length("excitation.duration", 100.0, 1e-4)  # exactly MAX_RUN_STEPS steps: accepted
    with pytest.raises(ParameterError) as info:
        check_run_length("excitation.duration", 100.0 + 1e-9, 1e-4)
    assert info.value.name == "excitation.duration" and "duration <= 100 s" in info.value.expected
    # a coarser step allows a longer run: the bound is on the steps
    check_run_length("duration", 250.0, 2.5e-4)


@pytest.mark.parametrize("section, key, bound", [
    ("design.loop", "grid_points", "2..101"),
    ("design", "partition_boxes", "1..256"),
    ("comparison", "max_evaluations", "2..256"),
    ("comparison", "twin_confirmations", "1..32"),
    ("comparison", "front_points", "2..64"),
    ("calibration", "max_iterations", "1..1000"),
    ("validation.monte_carlo", "chunk_size", "1..100000"),
])
def test_every_count_of_a_scenario_has_an_upper_bound(section, key, bound, tmp_path):
    (tmp_path / "s.toml").write_text(f"[{section}]\n{key} = 1000000000000\n")
    with pytest.raises(ParameterError) as info:
        load_scenario(tmp_path / "s.toml")
    assert info.value.name == f"{section}.{key}" and bound in info.value.expected, str(info.value)


@pytest.mark.parametrize("argv, message", [
    (["--threads", "1000"], "--threads = 1000: expected at most"),
    (["--subset-samples", "1000000"], "--subset-samples = 1000000: expected at most 100000 samples"),
])
def test_the_convergence_counts_are_bounded_before_any_design(argv, message, isolated, capsys):
    assert main(["convergence", "--out", "C", *argv]) == 2
    assert message in _one_line(capsys)
    assert list(isolated[1].iterdir()) == []


# ------------------------------------------------------------------ --workers


@pytest.mark.parametrize("command", ["compare", "reproduce", "validate", "bench"])
def test_workers_beyond_four_per_core_are_refused_naming_the_bound(command, isolated, capsys):
    _, cwd = isolated
    assert main([command, "--workers", "1000"]) == 2
    bound = WORKERS_PER_CORE * cores()
    assert _one_line(capsys) == (f"belt-twin {command}: error: --workers = 1000: expected at most {bound} workers "
                                 f"({WORKERS_PER_CORE} x the {cores()} usable cores)")
    assert list(cwd.iterdir()) == []


def test_the_worker_bound_itself_is_accepted_and_one_more_is_not():
    assert worker_count(max_workers()) == max_workers() == WORKERS_PER_CORE * cores()
    assert worker_count(None) == cores()
    with pytest.raises(ParameterError):
        worker_count(max_workers() + 1)


# ------------------------------------------------------------------ a folder no file can be written in


def test_a_run_folder_in_a_read_only_folder_is_one_line_exit_2(isolated, capsys, monkeypatch):
    _, cwd = isolated
    why = read_only_folder(cwd / "ro", monkeypatch)
    assert main(["excite", "--out", "ro/ex"]) == 2
    assert _one_line(capsys) == f"belt-twin excite: error: --out = 'ro/ex': expected a writable folder ({why})"
    assert list((cwd / "ro").iterdir()) == []


def test_bench_json_in_a_read_only_folder_is_refused_before_the_bench(isolated, capsys, monkeypatch):
    _, cwd = isolated
    why = read_only_folder(cwd / "ro", monkeypatch)
    assert main(["bench", "--quick", "--json", "ro/b.json"]) == 2
    assert _one_line(capsys) == f"belt-twin bench: error: --json = 'ro/b.json': expected a writable folder ({why})"


# ------------------------------------------------------------------ messages


@pytest.mark.parametrize("toml, message", [
    # a section whose checks name their own fields in full: one prefix
    ("[comparison]\nbudget_fraction = 2.0\n", "comparison.budget_fraction = 2.0: expected "),
    ("[design.loop]\ngrid_points = -1\n", "design.loop.grid_points = -1: expected a whole number in 2..101"),
    ("[design.loop]\nmin_decay_rate = -1.0\n", "design.loop.min_decay_rate = -1.0: expected a decay rate >= 0"),
    ("[excitation]\nduration = nan\n", "excitation.duration = nan: expected a finite real number"),
])
def test_a_bad_setting_is_named_with_one_prefix(toml, message, tmp_path):
    (tmp_path / "s.toml").write_text(toml)
    with pytest.raises(ParameterError) as info:
        load_scenario(tmp_path / "s.toml")
    assert str(info.value).startswith(message), str(info.value)
    parts = info.value.name.split(".")
    assert all(a != b for a, b in zip(parts, parts[1:])), info.value.name


def test_a_name_is_qualified_once_whatever_its_section_already_says():
    assert qualified("comparison", "budget_fraction") == "comparison.budget_fraction"
    assert qualified("comparison", "comparison.budget_fraction") == "comparison.budget_fraction"
    assert qualified("design.loop", "loop.grid_points") == "design.loop.grid_points"
    assert qualified("design.loop", "design.loop.grid_points") == "design.loop.grid_points"
    assert qualified("plant", "lugre_drive.coulomb") == "plant.lugre_drive.coulomb"
    assert qualified("", "duration") == "duration"
    err = ParameterError("budget_fraction", 2.0, "x").within("comparison").within("comparison")
    assert err.name == "comparison.budget_fraction"


@pytest.mark.parametrize("value, shown", [
    (np.float64(math.nan), "nan"),
    (np.float64(0.25), "0.25"),
    (np.float32(0.5), "0.5"),
    (np.int64(3), "3"),
    (np.bool_(True), "True"),
    (np.array([1.0, np.inf]), "[1.0, inf]"),
    (np.array([[1.0, 2.0]]), "[[1.0, 2.0]]"),
    ((np.float64(1.5), 2), "(1.5, 2)"),
    ({"iae": np.float64(0.1)}, "{'iae': 0.1}"),
    ("tcp://host:1", "'tcp://host:1'"),
    (float("-inf"), "-inf"),
])
def test_values_are_printed_as_a_person_writes_them(value, shown):
    assert written(value) == shown
    assert str(ParameterError("robust_lq.K[1]", value, "a finite gain")) == f"robust_lq.K[1] = {shown}: expected " \
                                                                          "a finite gain"
    assert "np." not in str(ParameterError("x", value, "y"))


def test_a_parameter_error_still_pickles_with_its_value():
    import pickle

    err = pickle.loads(pickle.dumps(ParameterError("K", np.float64(math.nan), "finite")))
    assert str(err) == "K = nan: expected finite" and math.isnan(err.value)


# ------------------------------------------------------------------ a byte-order mark


def _log_text(n: int = 600) -> str:
    rows = ["t,tau,theta_d,theta_l"] + [f"{1e-3 * k!r},0.0,0.0,0.0" for k in range(n)]
    return "\n".join(rows) + "\n"


def test_a_log_with_a_byte_order_mark_reads_as_the_same_log(tmp_path):
    from twin.calibration.log import read_log
    from twin.scenario import Scenario

    plain, marked = tmp_path / "plain.csv", tmp_path / "marked.csv"
    plain.write_text(_log_text(), encoding="utf-8")
    marked.write_text(_log_text(), encoding="utf-8-sig")
    assert marked.read_bytes()[:3] == b"\xef\xbb\xbf"
    a, b = read_log(plain, scenario=Scenario()), read_log(marked, scenario=Scenario())
    for column in ("t", "tau", "theta_d", "theta_l"):
        np.testing.assert_array_equal(getattr(a, column), getattr(b, column))


def test_a_log_missing_a_column_names_the_header_without_the_mark(tmp_path):
    from twin.calibration.log import read_log
    from twin.scenario import Scenario

    log = tmp_path / "log.csv"
    log.write_text("t,tau\n0.0,0.0\n", encoding="utf-8-sig")
    with pytest.raises(ParameterError) as info:
        read_log(log, scenario=Scenario())
    assert info.value.expected.endswith("it has t, tau") and "\ufeff" not in str(info.value)


def test_a_scenario_file_with_a_byte_order_mark_loads(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("duration = 1.5\n", encoding="utf-8-sig")
    assert load_scenario(path).duration == 1.5
