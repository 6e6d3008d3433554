"""Help texts for the terminal: the modules' reST docstrings as plain text.

The command modules' docstrings are their ``--help`` descriptions. They are
written for the API documentation (``belt-twin`` in double back-quotes,
``:mod:`twin.bench``` roles); :func:`plain` turns that markup into plain
words, and :class:`PlainHelpFormatter` applies it to every description and
help string while keeping the docstring's paragraphs.
"""

from __future__ import annotations

import argparse
import re
import textwrap

_ROLE = re.compile(r":[a-z]+:`~?([^`<]*?)(?:\s*<[^>]*>)?`")  # :mod:`twin.bench`, :func:`~a.b`, :ref:`x <y>`
_LITERAL = re.compile(r"``([^`]+)``")
_EMPHASIS = re.compile(r"(?<![`\w])`([^`]+)`(?!`)")


def _role(match: re.Match) -> str:
    text = match.group(1).strip()
    return text.rsplit(".", 1)[-1] if match.group(0).startswith((":func:`~", ":class:`~", ":meth:`~",
                                                                  ":mod:`~", ":data:`~")) else text


def plain(text: str | None) -> str | None:
    """``text`` without reST markup: roles become their target, literals and emphasis their words."""
    if text is None:
        return None
    text = _ROLE.sub(_role, text)
    text = _LITERAL.sub(r"\1", text)
    text = _EMPHASIS.sub(r"\1", text)
    return text.replace("::\n", ":\n")


class PlainHelpFormatter(argparse.HelpFormatter):
    """The default formatter, on plain text, filling each paragraph of a description on its own."""

    def _fill_text(self, text, width, indent):
        paragraphs = re.split(r"\n\s*\n", textwrap.dedent(plain(text)).strip())
        out = []
        for p in paragraphs:
            lines = p.splitlines()
            if any(line.startswith(("    ", "- ")) for line in lines):  # a literal block or a list: as written
                out.append("\n".join(indent + line for line in lines))
            else:
                out.append(textwrap.fill(" ".join(line.strip() for line in lines), width,
                                         initial_indent=indent, subsequent_indent=indent))
        return "\n\n".join(out)

    def _expand_help(self, action):
        return plain(super()._expand_help(action))


class PlainArgumentParser(argparse.ArgumentParser):
    """An argument parser whose help is plain text (:class:`PlainHelpFormatter`)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", PlainHelpFormatter)
        super().__init__(*args, **kwargs)
