"""The architecture of docs/architecture.md: the import contracts hold, each catches its violation,
every folder says what it is and may use, and no module grows past ~350 lines without a reason.

The contracts live in pyproject.toml (``[tool.importlinter]``) and are checked by import-linter
on this checkout (``PYTHONPATH`` set to it, so an installed ``twin`` elsewhere is not what is
checked).
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MAX_LINES = 350  # above it, the module docstring states why, in a paragraph starting "Size:"
LINT = ("import sys; from importlinter.cli import lint_imports; "
        "sys.exit(lint_imports(no_cache=True, no_logo=True))")


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.run([sys.executable, "-c", LINT], cwd=root, env=env, capture_output=True, text=True,
                          timeout=300)


def _contracts() -> dict[str, str]:
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]
    return {c["id"]: c["name"] for c in config["contracts"]}


def test_the_checkout_keeps_every_contract():
    result = _lint(REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    for name in _contracts().values():
        assert f"{name} KEPT" in " ".join(result.stdout.split()), name


# One planted import per contract: (contract id, file, line appended).
PLANTS = [
    ("controllers-standalone", "controllers/spec.py", "import twin.errors"),
    ("reduced-without-mujoco", "twin/reduced/model.py", "import mujoco"),
    ("design-without-mujoco", "twin/design/problem.py", "import mujoco"),
    ("design-without-mujoco", "twin/design/loop_models.py", "from twin.plant.encoders import quantize_angle"),
    ("design-without-mujoco", "twin/design/bristle.py", "from twin.engine.scalar import run_closed_loop"),
    ("physics-below-presentation", "twin/runs/metrics.py", "from twin.review import write_session"),
    ("physics-without-presentation-libraries", "twin/plant/builder.py", "import matplotlib"),
    ("commands-only-from-cli", "twin/paper/reproduce.py", "from twin.commands import scenario_from_args"),
    ("physics-below-presentation", "twin/engine/batch.py", "from twin.validation import budget"),
    ("physics-without-presentation-libraries", "twin/engine/scalar.py", "import matplotlib"),
    ("studies-through-the-engine", "twin/paper/comparison/study.py", "from twin.validation.montecarlo import run_chunk"),
    ("studies-through-the-engine", "twin/calibration/fit.py", "import twin.validation.outcome"),
    ("layers", "twin/plant/physics.py", "from twin.runs.trajectory import Trajectory"),
    ("layers", "twin/runs/metrics.py", "from twin.engine.scalar import run_closed_loop"),
    ("layers", "twin/engine/loop.py", "from twin.review import write_session"),
    ("layers", "twin/process/executors.py", "from twin.engine.sweep import Task"),
    ("layers", "twin/unplaced/__init__.py", '"""A folder no layer names."""'),
]


@pytest.mark.parametrize("contract, rel, line", PLANTS, ids=[f"{c}:{r}" for c, r, _ in PLANTS])
def test_each_contract_catches_a_planted_violation(tmp_path, contract, rel, line):
    for part in ("twin", "controllers"):
        shutil.copytree(REPO / part, tmp_path / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    target = tmp_path / rel
    target.parent.mkdir(parents=True, exist_ok=True)
    with target.open("a", encoding="utf-8") as f:
        f.write("\n" + line + "\n")
    result = _lint(tmp_path)
    out = " ".join(result.stdout.split())
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"{_contracts()[contract]} BROKEN" in out, result.stdout


def _packages() -> list[Path]:
    return sorted(p.parent for p in (REPO / "twin").rglob("__init__.py") if p.parent != REPO / "twin")


def test_every_folder_says_what_it_is_and_what_it_may_use():
    assert len(_packages()) >= 10
    for package in _packages():
        doc = ast.get_docstring(ast.parse((package / "__init__.py").read_text(encoding="utf-8"))) or ""
        assert doc.split("\n\n")[0].strip(), f"{package.relative_to(REPO)}: no docstring"
        assert "may use" in doc.lower() or "imported only by" in doc.lower(), \
            f"{package.relative_to(REPO)}/__init__.py: say what the part may use"


def test_no_module_above_350_lines_without_a_stated_reason():
    long = []
    for path in sorted([*(REPO / "twin").rglob("*.py"), *(REPO / "controllers").rglob("*.py")]):
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) <= MAX_LINES:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        if not any(p.lstrip().startswith("Size:") for p in doc.split("\n\n")):
            long.append(f"{path.relative_to(REPO)}: {len(text.splitlines())} lines")
    assert not long, "split these or give the reason in a 'Size:' paragraph of the docstring: " + ", ".join(long)
