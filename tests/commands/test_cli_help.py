"""``belt-twin --version`` and help texts in plain words (no reST markup)."""

from __future__ import annotations

import importlib.metadata
import re

import pytest

from twin.cli import COMMAND_MODULES, build_parser, main
from twin.commands.helptext import plain

MARKUP = re.compile(r"``|:[a-z]+:`|`[^`\s][^`]*`")


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"belt-twin {importlib.metadata.version('belt-twin')}"


@pytest.mark.parametrize("command", COMMAND_MODULES)
def test_help_has_no_rest_markup(command):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    text = sub.format_help()
    assert not MARKUP.findall(text), MARKUP.findall(text)
    assert f"belt-twin {command}" in text


def test_plain_turns_roles_and_literals_into_words():
    assert plain("see ``belt-twin reproduce`` and :mod:`twin.bench`, :func:`~twin.render.video.render` "
                 "and `x`") == "see belt-twin reproduce and twin.bench, render and x"
