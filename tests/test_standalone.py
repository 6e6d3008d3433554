"""The project stands alone: no file cites the brief it was built from, a folder outside it, or an issue number.

A reader of a clone has neither the brief nor the issue tracker, so a reference to either is a
dead end. Every tracked text file (code, tests, docs, settings) is read.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT = (".py", ".md", ".toml", ".xml", ".txt", ".cfg", ".sh", ".yml", ".yaml")
# written in pieces, so that this file does not cite what it forbids
FORBIDDEN = re.compile("|".join((r"DESIGN" r"\.md", r"\.\./" r"shared", r"\bshared/" r"paper",
                                 r"\b[Ii]ssues?\s+#?\d+", r"\b[Tt]asks?\s+#\d+")))


def _tracked() -> list[Path]:
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / n for n in names.splitlines() if n.endswith(TEXT) or (ROOT / n).name == "run"]


def test_no_tracked_file_cites_the_brief_a_folder_outside_or_an_issue():
    hits = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
            for p in _tracked() if p.is_file()
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1) if FORBIDDEN.search(line)]
    assert hits == []


@pytest.mark.parametrize("line", ["see DESIGN" ".md", "the paper in ../" "shared", "fixed in issue " "12",
                                  "(issues " "14 and 16)", "task #" "3"])
def test_the_check_bites(line):
    assert FORBIDDEN.search(line)


@pytest.mark.parametrize("line", ["docs/model.md", "a shared BLAS thread", "tissue 12", "the design's issue"])
def test_the_check_passes_plain_words(line):
    assert not FORBIDDEN.search(line)
