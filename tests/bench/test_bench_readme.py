"""The README's commands table: every time from the recorded bench, never typed by hand, its origin said."""

from __future__ import annotations

import copy
import datetime
import json
import re
from pathlib import Path

import pytest

from twin.bench import readme

ROOT = Path(__file__).resolve().parents[2]
RECORDED = ROOT / "docs" / "bench.json"


@pytest.fixture
def bench() -> dict:  # a file read: no module scope needed (each test may change its copy)
    return json.loads(RECORDED.read_text())


def test_the_readmes_table_is_the_recorded_benchs(bench):
    """``python -m twin.bench.readme docs/bench.json README.md`` after a bench is what makes this pass again."""
    assert readme.block_of((ROOT / "README.md").read_text(), "README.md") == readme.table(bench)


def test_the_recorded_bench_is_a_full_one_and_says_when_where_and_at_which_commit(bench):
    assert bench["quick"] is False  # the sizes, not CI's
    m = bench["machine"]
    assert datetime.datetime.fromisoformat(m["date_utc"]).utcoffset() == datetime.timedelta(0)
    assert re.fullmatch(r"[0-9a-f]{7,40}\+?", m["commit"]) and m["cores"] >= 1
    assert m["load_before"] is not None and m["load_after"] is not None
    head = readme.table(bench).splitlines()[0]
    assert m["date_utc"] in head and f"commit `{m['commit']}`" in head
    assert f"load average {m['load_before']:.2f} at the start, {m['load_after']:.2f} at the end" in head
    cells = readme.times(bench)
    assert cells["reproduce"] == readme._s(bench["reproduce"]["reproduce_s"])  # the bench's own figure


def test_the_table_has_every_subcommand_the_cli_lists_in_its_order():
    from twin.cli import COMMAND_MODULES, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert [name for name, _ in readme.COMMANDS] == list(sub.choices) and len(COMMAND_MODULES) >= len(sub.choices)


@pytest.mark.parametrize("seconds, text", [(0.0123, "0.012 s"), (0.38, "0.38 s"), (31.63, "31.6 s"),
                                           (119.94, "119.9 s"), (174.28, "2 min 54 s"), (642.4, "10 min 42 s")])
def test_seconds_are_written_as_a_person_writes_them(seconds, text):
    assert readme._s(seconds) == text


def test_the_full_convergence_study_has_one_time_in_its_help_and_in_the_readme():
    from twin.cli import build_parser
    from twin.convergence.study import FULL_STUDY_TIME

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    help_text = " ".join(sub.choices["convergence"].format_help().split())
    assert FULL_STUDY_TIME in help_text and "15 min" not in help_text
    assert FULL_STUDY_TIME in (ROOT / "README.md").read_text()


def test_a_command_the_bench_did_not_time_is_said_so_never_given_a_time(bench):
    b = copy.deepcopy(bench)
    b["commands"]["excite"] = {"command": "excite", "seconds": None, "code": None}
    b["commands"]["model"] = {"command": "model", "seconds": None, "code": 2}
    cells = readme.times(b)
    assert cells["excite"] == "not timed in this bench" and cells["model"] == "exited 2 in the bench"


def test_the_bench_says_how_far_its_figures_are_from_the_recorded_ones(bench):
    now = copy.deepcopy(bench)
    now["reproduce"]["reproduce_s"] = bench["reproduce"]["reproduce_s"] * 0.5
    lines = readme.against_recorded(now, bench)
    assert lines[0].startswith("against docs/bench.json (the README's times: ")
    m = bench["machine"]
    assert lines[0].endswith(f"load {m['load_before']:.2f} -> {m['load_after']:.2f}):")
    row = next(line for line in lines if line.startswith("  reproduce: "))
    assert row.endswith("(-50 %)")


def test_a_quick_bench_is_refused_in_one_line_and_the_readme_left_alone(bench, tmp_path, capsys):
    quick = dict(bench, quick=True)
    (tmp_path / "b.json").write_text(json.dumps(quick))
    target = tmp_path / "README.md"
    text = f"x\n{readme.BEGIN}\nold\n{readme.END}\n"
    target.write_text(text)
    assert readme.main([str(tmp_path / "b.json"), str(target)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--quick" in err
    assert target.read_text() == text
    assert readme.main([str(RECORDED), str(target)]) == 0 and readme.block_of(target.read_text()) == readme.table(bench)
