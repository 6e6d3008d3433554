"""A generated block of a Markdown file: the text between two marker comments, written only by code.

The README quotes numbers of the program (the headline verdicts of a
``reproduce``, the times of a ``belt-twin bench``); each such part sits
between a begin and an end marker, and a maintainer's tool
(:func:`update_main`) rewrites it from a run, never a hand. Tests compare the
block with what the code makes of a fresh or recorded run.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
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

    def write(self, path: Path, block: str) -> bool:
        """Put ``block`` into the file ``path``; ``True`` when the file changed (else it is not written)."""
        old = Path(path).read_text(encoding="utf-8")
        new = self.with_block(old, block, str(path))
        if new != old:
            Path(path).write_text(new, encoding="utf-8")
        return new != old


def update_main(argv: Sequence[str] | None, *, tool: str, source: str, markers: Markers,
                make_block: Callable[[Path], str], errors: tuple[type[BaseException], ...] = ()) -> int:
    """``python -m TOOL SOURCE README.md``: the block made from ``SOURCE`` written into the README.

    Exit 0 (one line: updated, or already so), 2 with one line naming the problem (nothing written).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print(f"usage: python -m {tool} {source} README.md", file=sys.stderr)
        return 2
    try:
        changed = markers.write(Path(args[1]), make_block(Path(args[0])))
    except (OSError, ValueError, *errors) as err:
        print(f"{tool}: error: {err}", file=sys.stderr)
        return 2
    print(f"{args[1]}: {markers.what} {'updated' if changed else 'unchanged: already the source'}")
    return 0
