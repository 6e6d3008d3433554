"""A generated block of a Markdown file: the text between two marker comments, written only by code.

The README quotes numbers of the program (the headline verdicts of a
``reproduce``, the times of a ``belt-twin bench``); each such part sits
between a begin and an end marker, and a maintainer's tool
(:func:`update_main`) rewrites it from a run, never a hand. Tests compare the
block with what the code makes of a fresh or recorded run.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Markers:
    """The two comment lines around a generated block, and what the block is (for messages)."""

    begin: str
    end: str
    what: str

    def block_of(self, text: str, where: str = "text") -> str:
        """The block between the markers (one of each, in order), its edge blank lines dropped."""
        if text.count(self.begin) != 1 or text.count(self.end) != 1 or text.index(self.begin) > text.index(self.end):
            raise ValueError(f"{where}: expected one {self.what} ({self.begin!r} ... {self.end!r})")
        return text.split(self.begin, 1)[1].split(self.end, 1)[0].strip("\n") + "\n"

    def with_block(self, text: str, block: str, where: str = "text") -> str:
        """``text`` with its block replaced by ``block``."""
        self.block_of(text, where)
        head, rest = text.split(self.begin, 1)
        return head + self.begin + "\n\n" + block.strip("\n") + "\n\n" + self.end + rest.split(self.end, 1)[1]

    def present(self, text: str) -> bool:
        """Whether ``text`` holds either marker (a malformed pair is then refused by :meth:`with_block`)."""
        return self.begin in text or self.end in text


def with_blocks(text: str, blocks: Mapping[Markers, str | None], where: str = "text") -> str:
    """``text`` with each block put where its markers are; ``ValueError`` when it holds none of them, or
    one whose block is ``None`` (the source has none: the old one must not stay as if renewed)."""
    present = [m for m in blocks if m.present(text)]
    if not present:
        raise ValueError(f"{where}: expected one " + " or ".join(f"{m.what} ({m.begin!r} ... {m.end!r})"
                                                                  for m in blocks))
    for m in present:
        if blocks[m] is None:
            raise ValueError(f"{where}: holds a {m.what}, which the source does not")
        text = m.with_block(text, blocks[m], where)
    return text


def write_blocks(path: Path, blocks: Mapping[Markers, str]) -> bool:
    """:func:`with_blocks` on the file ``path``; ``True`` when it changed (else it is not written)."""
    old = Path(path).read_text(encoding="utf-8")
    new = with_blocks(old, blocks, str(path))
    if new != old:
        Path(path).write_text(new, encoding="utf-8")
    return new != old


def update_main(argv: Sequence[str] | None, *, tool: str, source: str,
                make_blocks: Callable[[Path], Mapping[Markers, str]],
                errors: tuple[type[BaseException], ...] = ()) -> int:
    """``python -m TOOL SOURCE FILE...``: the blocks made from ``SOURCE`` written into each file.

    Exit 0 (one line per file: updated, or already so), 2 with one line naming the problem
    (no file written: every file is checked before the first is written).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 2:
        print(f"usage: python -m {tool} {source} FILE...", file=sys.stderr)
        return 2
    try:
        blocks = make_blocks(Path(args[0]))
        texts = {t: Path(t).read_text(encoding="utf-8") for t in args[1:]}
        new = {t: with_blocks(old, blocks, t) for t, old in texts.items()}  # every target first: nothing half-done
        for t, text in new.items():
            if text != texts[t]:
                Path(t).write_text(text, encoding="utf-8")
    except (OSError, ValueError, *errors) as err:
        print(f"{tool}: error: {err}", file=sys.stderr)
        return 2
    changed = {t: new[t] != texts[t] for t in texts}
    for target, did in changed.items():
        print(f"{target}: generated blocks {'updated' if did else 'unchanged: already the source'}")
    return 0
