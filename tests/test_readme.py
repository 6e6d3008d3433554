"""The README and docs/ as a new user meets them: every Python block runs as written, every
shell example names real subcommands and flags, every link resolves, the README fits on a screen.

Contract for every ```python block of README.md and of docs/ (docs/maintainers/ included):

- it runs on its own, as written, both as a script (``python block.py``) and
  pasted into ``python -`` (stdin: no ``__file__``, ``__main__`` not importable),
  with the repository on ``PYTHONPATH`` and nothing defined beforehand;
- in an empty temporary working folder (what it writes stays there), with
  ``HOME`` and the XDG folders in another, ``MUJOCO_GL=egl``, no display;
- within :data:`BLOCK_TIMEOUT_S` seconds per run (the two runs go at once); keep
  each block to a few CPU seconds: use short durations and small sizes (``Scenario(duration=0.2)``, ``samples=2``, ``size=(160, 120)``) where
  a block computes; it must exit 0.

A block that cannot run here (a fragment that needs the reader's own objects, a
study script too heavy for the suite) is fenced ```python no-run instead, and is
listed in :data:`NOT_RUN`: a block is either run or visibly marked, and a new
``no-run`` block fails :func:`test_the_blocks_not_run_are_the_listed_ones` until it
is listed. Each block runs once, in the file where it lives.

Shell examples go in ```sh blocks: every ``belt-twin SUB`` (or ``python -m twin
SUB``) they name is a subcommand of ``belt-twin --help`` and every ``--flag`` after
it is in that subcommand's ``--help``. Links: every relative link or image of
README.md, docs/ and assets/README.md names a file of the repository; nothing
points outside it.
"""

from __future__ import annotations

import contextlib
import io
import functools
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = tuple(sorted((ROOT / "docs").rglob("*.md")))
BLOCK_TIMEOUT_S = 180  # a shared, loaded machine; each block should need a few CPU seconds
README_MAX_LINES = 250
_FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
DOCUMENTS = (README, ROOT / "assets" / "README.md", *DOCS)
RUN, NOT_RUN_MARK = "python", "python no-run"

# The ```python no-run blocks, per file, and why none of them runs here.
NOT_RUN = {
    "docs/controllers.md": (1, "a fragment: the reader's own ControllerKind"),
    "docs/designs.md": (1, "a fragment: the reader's own continuous law"),
    "docs/maintainers/step-trials.md": (3, "the step trials' study scripts, too heavy for the suite"),
}


def _name(document: Path) -> str:
    return str(document.relative_to(ROOT))


def fenced_blocks(text: str) -> list[tuple[str, str]]:
    """Every fenced block of a markdown text, in order: (info string, body)."""
    return [(m.group(1).strip(), m.group(2)) for m in _FENCE.finditer(text)]


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a markdown text that run, in order."""
    return [body for info, body in fenced_blocks(text) if info == RUN]


def _blocks(info: str) -> list[tuple[str, int, str]]:
    """(file, its k-th such block from 1, body) over README.md and docs/."""
    found = []
    for document in (README, *DOCS):
        bodies = [body for kind, body in fenced_blocks(document.read_text()) if kind == info]
        found += [(_name(document), k, body) for k, body in enumerate(bodies, start=1)]
    return found


BLOCKS = _blocks(RUN)


def _environment(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(HOME=str(home), MUJOCO_GL="egl", PYTHONPATH=str(ROOT))
    for var in ("XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME"):
        env[var] = str(home / var.lower())
    return env


def test_the_readme_and_the_docs_have_python_blocks():
    assert len({name for name, _, _ in BLOCKS}) >= 6 and len(BLOCKS) >= 8


def test_the_blocks_not_run_are_the_listed_ones():
    """Every ```python no-run block is in NOT_RUN (with its count), and no other python fence exists."""
    counted: dict[str, int] = {}
    for name, _, _ in _blocks(NOT_RUN_MARK):
        counted[name] = counted.get(name, 0) + 1
    assert counted == {name: count for name, (count, _) in NOT_RUN.items()}
    for document in (README, *DOCS):
        for info, _ in fenced_blocks(document.read_text()):
            if info.split(" ")[0].lower() in ("python", "py", "python3", "pycon"):
                assert info in (RUN, NOT_RUN_MARK), f"{_name(document)}: ```{info} (```python or ```python no-run)"


#: The calls through which a block reaches the worker pool (the library's only process starter).
POOL_CALLS = ("workers", "executor", "reproduce(", "compare(", "validate(", "open_executor")


def starts_workers(code: str) -> bool:
    """Whether a block reaches the worker pool, where ``python -`` differs from a script: a worker started by
    forkserver or spawn re-imports ``__main__``, and piped in there is no file to import."""
    return any(call in code for call in POOL_CALLS)


def test_the_blocks_that_start_workers_are_also_run_from_stdin():
    """The stdin mode bites: the validation guide's Monte Carlo runs a pool; a block of plain calls does not."""
    runs = {name: starts_workers(code) for name, _, code in BLOCKS}
    assert runs["docs/validation.md"] and not runs["docs/twin.md"]


@pytest.mark.parametrize("name, index, code", BLOCKS, ids=[f"{n}#python{k}" for n, k, _ in BLOCKS])
def test_every_python_block_runs_as_written(name, index, code, tmp_path):
    """The block as a script and, where it starts workers (:func:`starts_workers`), through ``python -`` too,
    the two at once (each in its own folders). A plain script's pool, from a file and from stdin, is
    tests/test_reliability.py's test_7_9."""
    script = tmp_path / f"block{index}.py"
    script.write_text(code)
    runs = {}
    modes = (("script", [sys.executable, str(script)]), ("stdin", [sys.executable, "-"]))
    for mode, args in modes if starts_workers(code) else modes[:1]:
        cwd, home = tmp_path / mode / "cwd", tmp_path / mode / "home"
        cwd.mkdir(parents=True)
        home.mkdir()
        runs[mode] = subprocess.Popen(args, cwd=cwd, env=_environment(home), stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        outputs = {mode: p.communicate(input=code if mode == "stdin" else "", timeout=BLOCK_TIMEOUT_S)
                   for mode, p in runs.items()}
    finally:
        for p in runs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    for mode, p in runs.items():
        assert p.returncode == 0, f"{name} python block {index} ({mode}):\n{code}\n{outputs[mode][1][-3000:]}"


# --- the subcommands: belt-twin --help, each subcommand's --help, the README's table, the sh blocks ---

def _help_of(parser, argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as done:
        parser.parse_args(argv)
    assert done.value.code == 0
    return out.getvalue()


@pytest.fixture
def helps() -> dict[str, str]:
    """``belt-twin --help`` (key ``""``) and every subcommand's ``--help`` it lists, in this process."""
    return _helps()


@functools.cache
def _helps() -> dict[str, str]:  # parsed once per worker (the README's block runs spread over the workers)
    from twin.cli import build_parser

    parser = build_parser()
    top = _help_of(parser, ["--help"])
    listed = re.findall(r"^ {4}([a-z][\w-]*)\b", top, re.M)  # "    reproduce  the main job ..."
    assert len(listed) >= 10, top
    return {"": top} | {sub: _help_of(parser, [sub, "--help"]) for sub in listed}


def _subcommands(helps: dict[str, str]) -> list[str]:
    return [sub for sub in helps if sub]


def _flags(help_text: str) -> set[str]:
    return set(re.findall(r"(?<![\w-])--[a-z][\w-]*", help_text))


def test_the_readme_fits_on_a_screen_and_lists_every_subcommand(helps):
    text = README.read_text()
    assert len(text.splitlines()) <= README_MAX_LINES
    rows = re.findall(r"^\| `([a-z][\w-]*)` \|", text, re.M)
    missing = [sub for sub in _subcommands(helps) if sub not in rows]
    assert not missing, f"README.md has no row for {missing}"
    assert not [row for row in rows if row not in helps], "a README row names no subcommand"


_COMMAND = re.compile(r"(?:belt-twin|python -m twin)\s+(\S+)([^&|;]*)")


def _sh_commands() -> list[tuple[str, str, str]]:
    """(file, the subcommand or top-level flag as typed, the rest of that command) of every sh block."""
    found = []
    for document in (README, ROOT / "assets" / "README.md", *DOCS):
        for info, body in fenced_blocks(document.read_text()):
            if info not in ("sh", "bash", "console", "shell"):
                continue
            for line in body.splitlines():
                line = re.split(r"(?:^|\s)#", line, maxsplit=1)[0]  # a comment, not a command
                found += [(_name(document), m.group(1), m.group(2)) for m in _COMMAND.finditer(line)]
    return found


def test_the_docs_have_shell_examples():
    assert len(_sh_commands()) >= 20


def test_every_shell_example_names_a_subcommand_and_its_flags(helps):
    problems = []
    for name, sub, rest in _sh_commands():
        if sub.startswith("--"):  # belt-twin --version
            flags, known = {sub}, _flags(helps[""])
        elif sub not in helps:
            problems.append(f"{name}: `belt-twin {sub}` is no subcommand")
            continue
        else:
            flags, known = _flags(rest), _flags(helps[sub])
        problems += [f"{name}: `belt-twin {sub}` has no {flag}" for flag in sorted(flags - known)]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("document", DOCUMENTS, ids=_name)
def test_every_link_resolves_inside_the_repository(document):
    text = document.read_text()
    for target in _LINK.findall(text):
        if re.match(r"^[a-z]+://|^#|^mailto:", target):
            continue
        path = (document.parent / target.split("#")[0]).resolve()
        assert path.is_relative_to(ROOT) and path.exists(), f"{document.name}: {target}"
    # nothing outside a clone is cited: tests/test_standalone.py reads every tracked file


def test_gitignore_covers_what_the_commands_write_by_default():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    written = ["runs/paper/report.md", "runs/validation/session.rrd", "runs/.validation.validate-0123.resume",
               "runs/hinf__twin__vertex1/metrics.json", "hinf.mp4", "runs/design/controllers.json"]
    done = subprocess.run(["git", "check-ignore", "--no-index", *written], cwd=ROOT, capture_output=True,
                          text=True)
    assert sorted(done.stdout.split()) == sorted(written)
