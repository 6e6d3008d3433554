"""The vocabulary of docs/architecture.md holds in the code: the names it replaced do not come back.

Scanned as Python tokens (names, not prose or strings), so the readers of old
files, which name the old keys as strings, stay allowed.
"""

from __future__ import annotations

import io
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(p for d in ("twin", "controllers") for p in (ROOT / d).rglob("*.py"))

#: identifiers replaced by the vocabulary's names (docs/architecture.md, "Vocabulary")
REPLACED = {
    "gap": "backlash (half-width), backlash_angle (position) or mismatch (twin minus reduced)",
    "slack_gap": "idler_backlash", "LoadAngleGap": "LoadAngleMismatch", "load_angle_gap": "load_angle_mismatch",
    "gap_penetration_bound": "backlash_penetration_bound", "max_gap_rad": "max_mismatch_rad",
    "rms_gap_rad": "rms_mismatch_rad", "consistency_gap_rad": "consistency_mismatch_rad",
    "gap_tolerance": "mismatch_tolerance", "gap_worst": "worst_mismatch", "period_tolerance": "sample_time_tolerance",
    "iae_with_gap": "iae_with_backlash", "iae_gap_closed": "iae_backlash_closed", "start_in_gap": "start_in_backlash",
}
MUJOCO_OPTIONS = {"opt", "option"}  # MuJoCo's own ``model.opt.timestep`` / ``spec.option.timestep``


def offences(source: str) -> list[str]:
    """``line: name (use ...)`` for each replaced name in ``source``'s code tokens."""
    out = []
    tokens = [t for t in tokenize.generate_tokens(io.StringIO(source).readline)
              if t.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.COMMENT, tokenize.INDENT, tokenize.DEDENT)]
    for i, t in enumerate(tokens):
        if t.type != tokenize.NAME:
            continue
        after_dot_of = tokens[i - 2].string if i >= 2 and tokens[i - 1].string == "." else None
        if t.string in REPLACED:
            out.append(f"{t.start[0]}: {t.string} (use {REPLACED[t.string]})")
        elif t.string == "timestep" and after_dot_of not in MUJOCO_OPTIONS:
            out.append(f"{t.start[0]}: timestep (use physics_timestep)")
        elif (t.string == "plant" and i + 2 < len(tokens) and tokens[i + 1].string == "="
              and tokens[i + 2].string in ('"twin"', '"reduced"', "'twin'", "'reduced'")):
            out.append(f"{t.start[0]}: plant={tokens[i + 2].string} (use plant_kind=)")
    return out


def test_the_scan_finds_each_kind_of_offence():
    planted = ('gap = 1\nm.physics_timestep = m.timestep\nm.opt.timestep = 1\n'
               'run(plant="twin")\nread({"max_gap_rad": 1})\n')
    assert offences(planted) == ["1: gap (use " + REPLACED["gap"] + ")", "2: timestep (use physics_timestep)",
                                 '4: plant="twin" (use plant_kind=)']


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_replaced_name_in_the_code(path):
    assert offences(path.read_text()) == []
