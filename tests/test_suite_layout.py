"""The suite's own contract for its parallel run (pytest-xdist, ``--dist loadgroup``, pyproject.toml).

Under ``loadgroup`` a test without an ``xdist_group`` mark goes to whichever
worker is free, so a module-scoped fixture would be built once per worker that
runs a test of its file (a whole ``reproduce``, a calibration fit, twice). A file
that defines one marks itself with a module-level ``pytestmark`` group; a test
may add a group of its own (its fixture then is built on its own worker). Files
that share a session fixture of their folder's ``conftest.py`` share its group.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

TESTS = Path(__file__).resolve().parent
SHARED_SCOPES = {"module", "package", "session"}


def _shared_fixtures(tree: ast.Module) -> list[str]:
    """Names of the functions decorated ``@pytest.fixture(scope=<module|package|session>)``."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for deco in node.decorator_list:
            if isinstance(deco, ast.Call) and ast.unparse(deco.func) in ("pytest.fixture", "fixture"):
                scope = next((k.value for k in deco.keywords if k.arg == "scope"), None)
                if isinstance(scope, ast.Constant) and scope.value in SHARED_SCOPES:
                    found.append(node.name)
    return found


def _module_group(tree: ast.Module) -> str | None:
    """The name of the module-level ``pytestmark = pytest.mark.xdist_group(NAME)``, if any."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and [ast.unparse(t) for t in node.targets] == ["pytestmark"]:
            for call in ast.walk(node.value):
                if isinstance(call, ast.Call) and ast.unparse(call.func) == "pytest.mark.xdist_group" \
                        and call.args and isinstance(call.args[0], ast.Constant):
                    return call.args[0].value
    return None


def test_the_rule_sees_a_shared_fixture_and_its_group():
    planted = ast.parse('import pytest\n@pytest.fixture(scope="module")\ndef run(): ...\n'
                        '@pytest.fixture\ndef cheap(): ...\n')
    assert _shared_fixtures(planted) == ["run"] and _module_group(planted) is None
    marked = ast.parse('import pytest\npytestmark = pytest.mark.xdist_group("run")\n')
    assert _module_group(marked) == "run"


def test_every_file_with_a_module_scoped_fixture_runs_on_one_worker():
    files = sorted(TESTS.rglob("test_*.py"))
    assert len(files) > 50
    missing, groups = [], {}
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        shared, group = _shared_fixtures(tree), _module_group(tree)
        if shared and group is None:
            missing.append(f"{path.relative_to(TESTS)} ({', '.join(shared)})")
        if group is not None:
            groups.setdefault(group, []).append(str(path.relative_to(TESTS)))
    assert not missing, "add pytestmark = pytest.mark.xdist_group(NAME) to: " + "; ".join(missing)
    # one group per file, no file waits on another; but files that read one costly session fixture of their
    # folder's conftest.py are one group, so that one worker builds it once for all of them
    shared = {g: f for g, f in groups.items() if len(f) > 1}
    for group, names in shared.items():
        folders = {str(Path(n).parent) for n in names}
        assert len(folders) == 1, (group, names)
        conftest = TESTS / folders.pop() / "conftest.py"
        fixtures = _shared_fixtures(ast.parse(conftest.read_text(encoding="utf-8"))) if conftest.is_file() else []
        assert fixtures, f"group {group!r} spans {names} without a shared fixture in {conftest}"
        for n in names:
            assert any(f in (TESTS / n).read_text(encoding="utf-8") for f in fixtures), (group, n, fixtures)
    assert set(shared) <= {"paper"}  # the one shared group today: the paper's reproduce
    assert "test_calibration.py" in " ".join(f for fs in groups.values() for f in fs)  # the rule was seen at work


def _twin_imports(tree: ast.Module, *, top_level_only: bool = False) -> list[str]:
    """The ``twin`` modules a test file imports (``top_level_only``: at module level, not inside a function)."""
    nodes = tree.body if top_level_only else ast.walk(tree)
    names = []
    for node in nodes:
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return [n for n in names if n == "twin" or n.startswith("twin.")]


def test_the_controllers_tests_import_no_twin():
    """tests/controllers test ``controllers`` alone: their models come from tests/support/paper_problem.npz."""
    planted = ast.parse("import numpy\ndef f():\n    from twin.scenario import Scenario\n")
    assert _twin_imports(planted) == ["twin.scenario"] and _twin_imports(planted, top_level_only=True) == []
    files = sorted((TESTS / "controllers").glob("test_*.py"))
    assert len(files) >= 8
    found = {str(p.relative_to(TESTS)): _twin_imports(ast.parse(p.read_text(encoding="utf-8"))) for p in files}
    assert {f: names for f, names in found.items() if names} == {}
    support = ast.parse((TESTS / "support" / "paper_problem.py").read_text(encoding="utf-8"))
    assert _twin_imports(support, top_level_only=True) == []  # twin only inside the function that rewrites the file


def test_the_parallel_run_is_configured_and_mutmut_stays_in_one_process():
    config = tomllib.loads((TESTS.parent / "pyproject.toml").read_text(encoding="utf-8"))
    addopts = config["tool"]["pytest"]["ini_options"]["addopts"].split()
    assert "--dist" in addopts and addopts[addopts.index("--dist") + 1] == "loadgroup"
    assert "-n" in addopts
    assert any(dep.startswith("pytest-xdist") for dep in config["project"]["optional-dependencies"]["test"])
    mutmut = config["tool"]["mutmut"]["pytest_add_cli_args"]
    assert mutmut[mutmut.index("-n") + 1] == "0"  # after addopts' -n: mutmut's own pytest runs never distribute
