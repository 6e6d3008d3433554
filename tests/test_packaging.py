"""Packaging: the MJCF assets are found from the editable install and from a built wheel;
the wheel carries both packages and the console script; CI runs the README's test command."""

from __future__ import annotations

import email.parser
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import twin
import twin.plant.assets

# its module-scoped fixtures are built once: the whole file runs on one xdist worker (pyproject.toml)
pytestmark = pytest.mark.xdist_group("packaging")

REPO = Path(__file__).resolve().parents[1]
ASSETS = ("belt_drive.xml", "scene.xml")


def test_editable_install_finds_the_assets():
    folder = twin.plant.assets.assets_dir()
    candidates = (Path(twin.__file__).resolve().parent / "assets", REPO / "assets")
    assert folder in candidates
    for name in ASSETS:
        assert twin.plant.assets.asset_path(name).is_file()
        assert twin.plant.assets.asset_path(name).parent == folder


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from this checkout with the installed hatchling (no network)."""
    out = tmp_path_factory.mktemp("wheel")
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
         "--no-cache-dir", "-q", "-w", str(out), str(REPO)],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    wheels = list(out.glob("belt_twin-*.whl"))
    assert len(wheels) == 1
    return wheels[0]


def test_wheel_contains_the_packages_and_the_assets(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        for name in ASSETS:
            assert f"twin/assets/{name}" in names
            assert zf.read(f"twin/assets/{name}") == (REPO / "assets" / name).read_bytes()
        for module in ("twin/__init__.py", "twin/plant/assets.py", "twin/cli.py", "twin/commands/model.py",
                       "controllers/__init__.py"):
            assert module in names
        assert not any(n.startswith("tests/") for n in names)
        info = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
        entry_points = zf.read(info).decode()
        metadata = email.parser.Parser().parsestr(
            zf.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode())
    assert re.search(r"^belt-twin = twin\.cli:main$", entry_points, re.M)
    requires = metadata.get_all("Requires-Dist")
    mujoco = [r.replace(" ", "") for r in requires if r.startswith("mujoco") and "extra" not in r]
    assert len(mujoco) == 1 and mujoco[0].startswith("mujoco[sysid]")  # the toolbox: calibrate
    assert set(mujoco[0].removeprefix("mujoco[sysid]").split(",")) == {">=4.0.1", "<4.2"}  # the pin of pyproject
    assert {"test", "gpu"} <= set(metadata.get_all("Provides-Extra"))
    # the GPU backend's MuJoCo Warp, of the MuJoCo minor the base pins, only with the gpu extra
    written = [r.replace(" ", "").replace('"', "'") for r in requires]
    assert [r for r in written if "extra=='gpu'" in r] == ["mujoco-warp==4.1.*;extra=='gpu'"]


def test_installed_wheel_finds_its_own_assets(wheel, tmp_path):
    """Unpacked as site-packages would hold it, ``twin.plant.assets`` points inside the wheel's tree.

    ``-S`` keeps the editable install (and everything else in site-packages)
    off ``sys.path``; ``twin.plant.assets`` needs only the standard library.
    """
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import twin.plant.assets as a; "
            "print(a.__file__); print(a.assets_dir()); print(a.asset_path('scene.xml'))")
    result = subprocess.run([sys.executable, "-S", "-c", code, str(site)], cwd=tmp_path,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    module, folder, scene = result.stdout.split("\n")[:3]
    assert Path(module) == site / "twin" / "plant" / "assets.py"  # the module, not the data folder
    assert Path(folder) == site / "twin" / "assets"
    assert Path(scene).is_file() and Path(scene).parent == Path(folder)


def test_pyproject_declares_the_distribution():
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["name"] == "belt-twin"
    assert project["scripts"] == {"belt-twin": "twin.cli:main"}
    deps = " ".join(project["dependencies"])
    for dep in ("mujoco", "dm-control", "numpy", "scipy", "cvxpy", "clarabel", "rerun-sdk"):
        assert dep in deps
    test_extra = " ".join(project["optional-dependencies"]["test"])
    for dep in ("pytest", "hypothesis", "hatchling"):
        assert dep in test_extra
    assert "mujoco-warp" not in test_extra  # the tests pass without a GPU or its backend
    assert project["optional-dependencies"]["gpu"] == ["mujoco-warp==4.1.*"]


def _readme_commands() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```(?:sh|bash|console)?\n(.*?)```", text, re.S)
    assert block, "README.md must open with the set-up commands"
    return [line.strip() for line in block.group(1).splitlines() if line.strip()]


def test_ci_runs_exactly_the_readme_test_command():
    commands = _readme_commands()
    assert len(commands) == 2
    install_and_run, install_and_test = commands
    assert install_and_run.startswith("pip install -e .") and "belt-twin" in install_and_run
    assert '".[test]"' in install_and_test and "pytest" in install_and_test
    ci = [line.strip() for line in (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    assert install_and_test in ci
