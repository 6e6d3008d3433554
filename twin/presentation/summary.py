"""The short summary a command prints on the terminal when it ends.

Every command that writes a run folder (``reproduce``, ``validate``,
``compare``, ``calibrate``, ...) ends with the same three blocks on stdout,
after its progress lines (which go to stderr):

0. the designs that ran, where the command runs designs: the design set
   (matched, hand or stored), then one line per design with its ``W_e`` and
   whether it is certified (the checks that do not hold named);
1. the verdicts, one line each: ``holds`` / ``FAILS`` (``not run`` for a
   check that did not run, ``info`` for a measurement), then the
   controller or subject judged, then what was tested and the measured number;
2. the key metrics, one aligned text table;
3. where the files went: the run folder, then one line per file or folder of
   it with its size and what it is for, and the next command to try.

Build a :class:`Summary` and print :func:`format_summary` of it::

    from twin.presentation.summary import FileEntry, MetricTable, Summary, VerdictLine, format_summary

    text = format_summary(Summary(
        command="reproduce", headline="24 runs in 8.8 s", folder="runs/paper",
        verdicts=(VerdictLine(holds=True, subject="hinf", text="settles within 5 s"),),
        table=MetricTable(title="Key metrics", header=("controller", "settling (s)"),
                          rows=(("hinf", "3.71"),)),
        files=(FileEntry("report.md", "tables, figures and verdicts"),),
        next_steps=("belt-twin review runs/paper",)))

Nothing here imports the physics: the module is plain text formatting.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

#: How a verdict line starts, by outcome (``None``: a measurement, no pass/fail; ``NOT_RUN``: did not run).
NOT_RUN = "not run"
UNDECIDED = "undecided"  # ran, and its answer is not decided at the stated confidence
OUTCOME_WORDS = {True: "holds", False: "FAILS", None: "info", NOT_RUN: "not run", UNDECIDED: "undecided"}


@dataclass(frozen=True)
class VerdictLine:
    """One verdict: whether it holds, whom it judges, what was tested and measured (one line)."""

    holds: bool | None | str  # True, False, None (a measurement), NOT_RUN or UNDECIDED
    subject: str  # the controller judged, or "all"
    text: str  # the definition tested and the measured number, short


@dataclass(frozen=True)
class MetricTable:
    """A small table of already formatted cells (:func:`cell` formats numbers)."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class FileEntry:
    """One file or folder of the run folder (relative path) and what it is for."""

    relpath: str
    what: str


@dataclass(frozen=True)
class Summary:
    """Everything the terminal summary of one command shows."""

    command: str  # "reproduce", "validate", ...
    headline: str  # what ran, e.g. "24 runs in 8.8 s"
    folder: str | Path  # the run folder written
    designs: tuple[str, ...] = ()  # the design set's lines (twin.design.design_set.DesignSet.lines)
    verdicts: tuple[VerdictLine, ...] = ()
    table: MetricTable | None = None
    files: tuple[FileEntry, ...] = ()
    next_steps: tuple[str, ...] = field(default_factory=tuple)  # commands to try next


def cell(value, digits: int = 3) -> str:
    """A table cell: ``-`` for ``None`` or a non-finite float, ``digits`` significant digits otherwise."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}g}" if math.isfinite(value) else "-"
    return str(value)


def text_table(header: Sequence[str], rows: Iterable[Sequence[str]], *, indent: str = "  ") -> list[str]:
    """Lines of a plain-text table: columns left-aligned, two spaces apart."""
    rows = [tuple(str(c) for c in r) for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(header)]

    def line(cells):
        return (indent + "  ".join(c.ljust(w) for c, w in zip(cells, widths))).rstrip()

    return [line(header), line(["-" * w for w in widths])] + [line(r) for r in rows]


def human_size(n_bytes: int) -> str:
    """``512 B``, ``3.4 kB``, ``12 MB`` (powers of 1000)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            value = n_bytes / scale
            return f"{value:.0f} {unit}" if value >= 10 else f"{value:.1f} {unit}"
    return f"{n_bytes} B"


def disk_size(path: Path) -> int:
    """Bytes of a file, or of every file under a folder."""
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size if path.exists() else 0


def _file_line(folder: Path, entry: FileEntry) -> tuple[str, str, str] | None:
    path = folder / entry.relpath
    if not path.exists():
        return None
    if path.is_dir():
        n = sum(1 for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
        name = entry.relpath.rstrip("/") + "/"
        return name, f"{n} files, {human_size(disk_size(path))}", entry.what
    return entry.relpath, human_size(disk_size(path)), entry.what


def format_summary(summary: Summary) -> str:
    """The summary as text (no colour, no control characters), ending in a newline."""
    folder = Path(summary.folder)
    lines = [f"belt-twin {summary.command}: {summary.headline}"]
    if summary.designs:
        lines += ["", "Designs"] + [f"  {line}" for line in summary.designs]
    if summary.verdicts:
        lines += ["", "Verdicts"]
        width = max(len(OUTCOME_WORDS[v.holds]) for v in summary.verdicts)
        subject = max(len(v.subject) for v in summary.verdicts)
        lines += [f"  {OUTCOME_WORDS[v.holds]:<{width}}  {v.subject:<{subject}}  {v.text}"
                  for v in summary.verdicts]
    if summary.table is not None and summary.table.rows:
        lines += ["", summary.table.title] + text_table(summary.table.header, summary.table.rows)
    listed = [row for row in (_file_line(folder, e) for e in summary.files) if row is not None]
    lines += ["", f"Files in {folder} ({human_size(disk_size(folder))})"]
    if listed:
        lines += text_table(("file", "size", "what"), listed)[2:]  # no header: the rows say it
    for step in summary.next_steps:
        lines.append(f"Next: {step}")
    return "\n".join(lines) + "\n"


def print_summary(summary: Summary, *, stream: TextIO | None = None) -> None:
    """Write :func:`format_summary` to ``stream`` (stdout by default)."""
    print(format_summary(summary), end="", file=sys.stdout if stream is None else stream, flush=True)
