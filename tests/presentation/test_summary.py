"""The shared terminal summary (twin.presentation.summary) and the progress lines (twin.process.progress)."""

from __future__ import annotations

import io

from twin.presentation.summary import (FileEntry, MetricTable, Summary, VerdictLine, cell, format_summary,
                                       human_size)
from twin.process.progress import Progress


def _summary(folder):
    return Summary(
        command="demo", headline="2 runs in 1.0 s", folder=folder,
        verdicts=(VerdictLine(True, "hinf", "settles within 5 s"),
                  VerdictLine(False, "robust_lq", "oscillation 0.1 rad > 0.002 rad"),
                  VerdictLine(None, "all", "a measurement")),
        table=MetricTable("Key metrics", ("controller", "settling (s)"), (("hinf", cell(3.7149)),
                                                                           ("robust_lq", cell(None)))),
        files=(FileEntry("report.md", "the report"), FileEntry("figures", "the figures"),
               FileEntry("missing.txt", "not written")),
        next_steps=("belt-twin review DIR",))


def test_summary_lists_verdicts_table_and_the_files_written(tmp_path):
    (tmp_path / "report.md").write_text("x" * 1500)
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "a.png").write_bytes(b"y" * 2500)
    text = format_summary(_summary(tmp_path))
    lines = text.splitlines()
    assert lines[0] == "belt-twin demo: 2 runs in 1.0 s"
    assert lines[lines.index("Verdicts") + 1:lines.index("Verdicts") + 4] == [
        "  holds  hinf       settles within 5 s",
        "  FAILS  robust_lq  oscillation 0.1 rad > 0.002 rad",
        "  info   all        a measurement"]
    header = lines.index("Key metrics") + 1
    assert lines[header].split() == ["controller", "settling", "(s)"]
    assert lines[header + 2].split() == ["hinf", "3.71"] and lines[header + 3].split() == ["robust_lq", "-"]
    assert lines[header + 2].index("3.71") == lines[header].index("settling")  # columns aligned
    assert f"Files in {tmp_path} (4.0 kB)" in lines
    assert "  report.md  1.5 kB" in text and "figures/   1 files, 2.5 kB" in text
    assert "missing.txt" not in text  # only what was written
    assert lines[-1] == "Next: belt-twin review DIR" and text.endswith("\n")
    assert "\x1b" not in text


def test_human_sizes():
    assert [human_size(n) for n in (999, 1000, 48_000_000, 2_500_000_000)] == ["999 B", "1.0 kB", "48 MB",
                                                                               "2.5 GB"]


def test_progress_reports_given_seconds_and_counts_resumed_items():
    out = io.StringIO()
    p = Progress(5, stream=out)
    p.step("a", seconds=1.25)
    p.skip(3, "budget")
    p.skip(0, "nothing")
    p.step("b", seconds=0.5)
    assert out.getvalue().splitlines() == ["[1/5] a (1.25 s)", "[4/5] budget: 3 resumed", "[5/5] b (0.50 s)"]


def test_an_item_without_work_of_its_own_shows_no_time_and_a_timed_task_its_own():
    import time

    from twin.process.progress import timed

    out = io.StringIO()
    p = Progress(2, stream=out)
    p.step("hinf: W_e = 1.5, certified", timed=False)
    (value, seconds) = timed(lambda x, *, y: (time.sleep(0.02), x + y)[1], 1, y=2)
    assert value == 3 and 0.02 <= seconds < 1.0  # measured around the call, wherever it ran
    p.step("a run", seconds=seconds)
    lines = out.getvalue().splitlines()
    assert lines[0] == "[1/2] hinf: W_e = 1.5, certified" and lines[1] == f"[2/2] a run ({seconds:.2f} s)"
