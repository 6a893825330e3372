"""The layers of docs/architecture.md hold, and the test of them can fail.

The contract is import-linter's (``[tool.importlinter]`` in ``pyproject.toml``): a module
imports from its own layer and those below it. A second check, on the syntax trees, keeps
the imports where a reader looks for them: at the top of a module, except in the command
line (which loads each command's modules when it runs) and for a heavy optional dependency
loaded lazily, whose line says so.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("nature_game", "agents", "scenarios", "analysis")
#: The subpackages of nature_game, each a layer or part of one (``nature_game/``'s root holds
#: only the facade, ``__init__.py``, and the environment's versioned module).
SUBPACKAGES = {"base", "game", "envs", "policies", "exact", "learning", "cli"}


def _lint(directory: Path) -> subprocess.CompletedProcess:
    """import-linter on the packages in ``directory`` (found there first), no cache."""
    code = (
        "import sys, importlinter.cli as c; sys.exit(c.lint_imports(no_cache=True, no_logo=True))"
    )
    environment = {**os.environ, "PYTHONPATH": str(directory)}
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=directory,
        env=environment,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _copy(tmp_path: Path) -> Path:
    copy = tmp_path / "project"
    copy.mkdir()
    shutil.copy(ROOT / "pyproject.toml", copy)
    for package in PACKAGES:
        shutil.copytree(
            ROOT / package, copy / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    return copy


def test_the_layers_contract_holds(tmp_path):
    done = _lint(_copy(tmp_path))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 kept, 0 broken" in done.stdout


@pytest.mark.parametrize(
    ("module", "line"),
    [
        (
            "nature_game/base/errors.py",
            "import nature_game.game.rules",
        ),  # base imports a layer above
        ("nature_game/game/road.py", "from analysis import stats"),  # the game imports analysis
        ("agents/base.py", "import nature_game.policies.policy"),  # agents above the game layer
        ("nature_game/exact/model.py", "import nature_game.envs.spaces"),  # two siblings
        ("analysis/equilibrium.py", "import analysis.selfplay"),  # inside analysis
    ],
)
def test_an_upward_import_breaks_the_contract(module, line, tmp_path):
    copy = _copy(tmp_path)
    path = copy / module
    path.write_text(path.read_text() + f"\n{line}  # a deliberate upward import\n")
    done = _lint(copy)
    assert done.returncode == 1, done.stdout
    assert "1 broken" in done.stdout
    assert module.removesuffix(".py").replace("/", ".") in done.stdout


def test_nature_games_root_holds_only_the_facade():
    root = ROOT / "nature_game"
    modules = {path.name for path in root.glob("*.py")}
    packages = {path.name for path in root.iterdir() if (path / "__init__.py").is_file()}
    assert modules == {"__init__.py", "multilane_v0.py"}
    assert packages == SUBPACKAGES


def _in_function_imports(path: Path) -> list[tuple[int, str, str]]:
    """``(line, imported module, the line's text)`` of every import inside a function."""
    lines = path.read_text().splitlines()
    found = []
    for function in ast.walk(ast.parse("\n".join(lines))):
        if not isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(function):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                found.append((node.lineno, node.module or "", lines[node.lineno - 1]))
            elif isinstance(node, ast.Import):
                found += [(node.lineno, alias.name, lines[node.lineno - 1]) for alias in node.names]
    return found


def _modules_outside_the_command_line():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.relative_to(ROOT).parts[:2] != ("nature_game", "cli"):
                yield path


def test_no_module_of_the_project_is_imported_inside_a_function():
    """Outside the command line an import in a function hides an arrow from the contract's
    reader (import-linter sees it, a reader of the module's head does not)."""
    offenders = [
        f"{path.relative_to(ROOT)}:{line}: {module}"
        for path in _modules_outside_the_command_line()
        for line, module, _ in _in_function_imports(path)
        if module.split(".")[0] in PACKAGES
    ]
    assert offenders == []


def test_every_lazy_import_says_why():
    """A library imported inside a function is a heavy optional one, and its line says so."""
    silent = [
        f"{path.relative_to(ROOT)}:{line}: {text.strip()}"
        for path in _modules_outside_the_command_line()
        for line, _, text in _in_function_imports(path)
        if "# lazy:" not in text
    ]
    assert silent == []


def test_the_in_function_check_sees_an_import_in_a_function(tmp_path):
    path = tmp_path / "module.py"
    path.write_text("import os\n\ndef f():\n    from nature_game import base  # lazy: no\n")
    assert _in_function_imports(path) == [
        (4, "nature_game", "    from nature_game import base  # lazy: no")
    ]


#: The folders of ``tests/`` and the package each tests. nature_game's subpackages give their
#: own names; the other packages' are named for what they hold, since a folder named
#: ``agents``, ``scenarios`` or ``analysis`` would shadow the package itself on ``sys.path``.
MIRRORS = {
    **{name: f"nature_game.{name}" for name in SUBPACKAGES},
    "learners": "agents",
    "roads": "scenarios",
    "equilibria": "analysis",
    "tournaments": "analysis.tournaments",
    "reports": "analysis.reports",
}


def test_the_tests_mirror_the_packages():
    """Each folder of ``tests/`` with tests is one of :data:`MIRRORS`, and every package is
    tested in its folder."""
    folders = {
        path.name
        for path in (ROOT / "tests").iterdir()
        if path.is_dir() and any(path.glob("test_*.py"))
    }
    assert folders == set(MIRRORS)
    for package in MIRRORS.values():
        assert (ROOT / package.replace(".", "/") / "__init__.py").is_file(), package
