"""The README as a new user meets it: every Python block runs as written, every link resolves.

Contract for every ```python block of README.md (other engineers' sections too):

- it runs on its own, as written, both as a script (``python block.py``) and
  pasted into ``python -`` (stdin: no ``__file__``, ``__main__`` not importable),
  with the repository on ``PYTHONPATH`` and nothing defined beforehand;
- in an empty temporary working folder (what it writes stays there), with
  ``HOME`` and the XDG folders in another, ``MUJOCO_GL=egl``, no display;
- within :data:`BLOCK_TIMEOUT_S` seconds per run (the two runs go at once); keep
  each block to a few CPU seconds: use short durations and small sizes (``Scenario(duration=0.2)``, ``samples=2``, ``size=(160, 120)``) where
  a block computes; it must exit 0.

Shell examples go in ```sh blocks (not run here). Links: every relative link
or image of README.md, docs/*.md and assets/README.md names a file of the
repository; nothing points outside it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCK_TIMEOUT_S = 180  # a shared, loaded machine; each block should need a few CPU seconds
_FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
DOCUMENTS = (README, ROOT / "assets" / "README.md", *sorted((ROOT / "docs").glob("*.md")))


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a markdown text, in order."""
    return [m.group(1) for m in _FENCE.finditer(text)]


BLOCKS = python_blocks(README.read_text())


def _environment(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(HOME=str(home), MUJOCO_GL="egl", PYTHONPATH=str(ROOT))
    for var in ("XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME"):
        env[var] = str(home / var.lower())
    return env


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("index", range(len(BLOCKS)), ids=lambda i: f"block{i + 1}")
def test_every_python_block_runs_as_written(index, tmp_path):
    """The block as a script and through ``python -``, the two at once (each in its own folders)."""
    code = BLOCKS[index]
    script = tmp_path / f"block{index + 1}.py"
    script.write_text(code)
    runs = {}
    for mode, args in (("script", [sys.executable, str(script)]), ("stdin", [sys.executable, "-"])):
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
        assert p.returncode == 0, f"README python block {index + 1} ({mode}):\n{code}\n{outputs[mode][1][-3000:]}"


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: str(p.relative_to(ROOT)))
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
