"""The headline verdicts: rendered from the verdicts, carried from a report into the README and nowhere else.

That the README's list is a fresh run's is tests/paper/test_reproduce.py's (it has the run).
"""

from __future__ import annotations

import pytest

from twin.paper import headline
from twin.paper.claims import Verdict


def _verdict(claim, plant, holds, measured):
    return Verdict(claim, "hinf", plant, "vertex1", "a definition", holds, measured, "evidence")


VERDICTS = (_verdict("claim one", "twin", False, "IAE 0.367 vs robust_lq 0.292 rad s"),
            _verdict("claim two", "twin", True, "RMS 5e-3 rad"),
            _verdict("claim one", "reduced", False, "IAE 0.366 vs robust_lq 0.291 rad s"),
            _verdict("claim two", "reduced", None, "not run: the backlash changes no run"))


def test_one_item_per_claim_with_each_plants_outcome_and_numbers():
    text = headline.headline_markdown(VERDICTS, {"holds": True, "measured": "IAE 0.3 vs robust_lq 0.31 rad s"})
    items = text.splitlines()
    assert len(items) == 2 and all(i.startswith("- *claim ") and i.endswith(".") for i in items)
    assert ("**does not hold** on the twin (IAE 0.367 vs robust_lq 0.292 rad s); **does not hold** on the reduced "
            "model (IAE 0.366 vs robust_lq 0.291 rad s); the paper's LMI family, matched beside it: **holds** "
            "(IAE 0.3 vs robust_lq 0.31 rad s).") in items[0]
    # a claim the runs cannot test is "not run", never "holds"
    assert "**holds** on the twin (RMS 5e-3 rad); **not run** on the reduced model" in items[1]
    assert "LMI family" not in headline.headline_markdown(VERDICTS, None)


def test_the_block_is_carried_from_a_report_into_the_readme_and_nothing_else_changes(tmp_path):
    block = headline.headline_markdown(VERDICTS)
    run = tmp_path / "run"
    run.mkdir()
    (run / "report.md").write_text(f"# report\n\n{headline.BEGIN}\n\n{block}\n{headline.END}\n\n"
                                   f"{headline.METRICS_BEGIN}\n| a |\n{headline.METRICS_END}\nmore\n")
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\nbefore\n\n{headline.BEGIN}\n\n- *old* 0.1 rad\n\n{headline.END}\n\nafter\n")
    assert headline.main([str(run), str(readme)]) == 0
    text = readme.read_text()
    assert headline.block_of(text) == block
    assert text.startswith("# x\n\nbefore\n\n") and text.endswith(f"{headline.END}\n\nafter\n")
    assert headline.update_readme(run, readme) is False  # already the run's: not written again


@pytest.mark.parametrize("text", ["no markers", f"{headline.END}\n{headline.BEGIN}",
                                  f"{headline.BEGIN}\n{headline.BEGIN}\n{headline.END}"])
def test_a_readme_without_one_block_is_refused_in_one_line_and_left_alone(tmp_path, capsys, text):
    run = tmp_path / "run"
    run.mkdir()
    (run / "report.md").write_text(f"{headline.BEGIN}\n- *a*\n{headline.END}\n"
                                   f"{headline.METRICS_BEGIN}\n| a |\n{headline.METRICS_END}\n")
    readme = tmp_path / "README.md"
    readme.write_text(text)
    assert headline.main([str(run), str(readme)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "expected one headline block" in err and str(readme) in err
    assert readme.read_text() == text


def test_every_file_is_checked_before_any_is_written(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "report.md").write_text(f"{headline.BEGIN}\n- *new*\n{headline.END}\n"
                                   f"{headline.METRICS_BEGIN}\n| new |\n{headline.METRICS_END}\n")
    good, bad = tmp_path / "README.md", tmp_path / "other.md"
    good.write_text(f"{headline.BEGIN}\n- *old*\n{headline.END}\n")
    bad.write_text("no block")
    assert headline.main([str(run), str(good), str(bad)]) == 2
    assert "- *old*" in good.read_text()  # the second file refused: the first not written either
    assert headline.main([str(run), str(good)]) == 0
    assert headline.block_of(good.read_text()) == "- *new*\n" and headline.METRICS_BEGIN not in good.read_text()


def test_the_metrics_block_is_every_controller_on_both_plants_at_the_case():
    from twin.runs.folder import RunKey
    from twin.runs.metrics import METRIC_KEYS, StepMetrics

    m = StepMetrics(**{k: float(i + 1) for i, k in enumerate(METRIC_KEYS)})
    metrics = {RunKey("hinf", "twin", "vertex1"): m, RunKey("hinf", "reduced", "vertex1"): m,
               RunKey("hinf", "twin", "vertex2"): m}
    lines = headline.paper_case_metrics_markdown(metrics, "vertex1").splitlines()
    assert len(lines) == 4 and lines[0].startswith("| controller | plant | " + " | ".join(METRIC_KEYS[:2]))
    assert lines[2].startswith("| `hinf` | twin | 1 | 2 |") and lines[3].startswith("| `hinf` | reduced |")


def test_a_block_the_run_does_not_have_is_refused_never_left_as_if_renewed(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()  # a run without the LMI family: no families table in its report
    (run / "report.md").write_text(f"{headline.BEGIN}\n- *new*\n{headline.END}\n")
    doc = tmp_path / "comparison.md"
    text = f"{headline.FAMILIES_MARKERS.begin}\n| old |\n{headline.FAMILIES_MARKERS.end}\n"
    doc.write_text(text)
    assert headline.main([str(run), str(doc)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "both families table, which the source does not" in err
    assert doc.read_text() == text
