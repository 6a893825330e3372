"""The examples in the docs run: module doctests and the README's Python."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("nature_game", "agents", "scenarios", "analysis")


def _modules() -> list[str]:
    """Every module of the project's packages, found by walking them (none listed by hand)."""
    names = []
    for top in PACKAGES:
        package = importlib.import_module(top)
        names.append(top)
        names += [
            info.name
            for info in pkgutil.walk_packages(package.__path__, prefix=f"{top}.")
            if not info.name.endswith("__main__")  # running it is the command line's test
        ]
    return sorted(names)


MODULES = _modules()


@pytest.mark.parametrize("name", MODULES)
def test_module_examples(name):
    """Every module's doctests pass (a module without examples passes with none)."""
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


def test_the_modules_walked_include_every_file_and_their_examples():
    """The walk finds every module file, so no module's examples are left out."""
    files = {
        ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for top in PACKAGES
        for path in (ROOT / top).rglob("*.py")
        if path.name != "__main__.py"
    }
    assert set(MODULES) == files
    finder = doctest.DocTestFinder()
    with_examples = {
        name
        for name in MODULES
        if any(test.examples for test in finder.find(importlib.import_module(name)))
    }
    assert {"nature_game.game.engine", "agents.base", "scenarios"} <= with_examples


def test_readme_examples():
    result = doctest.testfile(
        str(ROOT / "README.md"), module_relative=False, optionflags=doctest.ELLIPSIS
    )
    assert result.attempted > 0 and result.failed == 0


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = re.search(r"<!-- test command -->\s*```sh\n(.+?)\n```", readme, re.S).group(1)
    assert "pytest" in command
    assert "<!-- test command -->" in ci  # .ci/run reads the command from the README


#: What the project is made of: CI's checkout is a copy of these, with no ``.git``.
PROJECT = (
    "README.md",
    "pyproject.toml",
    "constraints.txt",
    ".ci",
    "docs",
    "nature_game",
    "agents",
    "scenarios",
    "analysis",
    "benchmarks",
    "tests",
)


def _project_text_files():
    """The project's text files, read from the tree (not from git: CI's copy has none)."""
    for top in PROJECT:
        start = ROOT / top
        paths = [start] if start.is_file() else sorted(start.rglob("*"))
        for path in paths:
            if "__pycache__" in path.parts or not path.is_file():
                continue
            if path.suffix in {".py", ".md", ".toml", ".road", ".txt", ""}:
                yield path


def test_the_project_files_are_found():
    """The walk sees the files this test is about (a walk that found none would pass)."""
    found = {path.relative_to(ROOT).as_posix() for path in _project_text_files()}
    assert {"README.md", "docs/game.md", ".ci/run", "nature_game/cli/commands.py"} <= found


def test_the_project_stands_on_its_own():
    """Nothing points outside the repository: a user who clones it has no ../shared."""
    outside = re.compile(r"\.\./shared|SPEC\.md|SPEC section|SPEC's")
    offenders = [
        f"{path.relative_to(ROOT)}:{number}"
        for path in _project_text_files()
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
        if outside.search(line) and path.name != "test_docs.py"
    ]
    assert not offenders, offenders


def test_every_doc_a_file_names_exists():
    """``docs/NAME.md``, wherever it is named, is a file of the repository."""
    named = {
        match
        for path in _project_text_files()
        if path.name != "test_docs.py"
        for match in re.findall(r"docs/[\w.-]+\.md", path.read_text(errors="replace"))
    }
    assert named, "no doc is named anywhere"
    assert sorted(n for n in named if not (ROOT / n).is_file()) == []


def test_every_test_the_reliability_table_names_exists():
    """A promise of ``docs/reliability.md`` is held by tests that are there, in the file named."""
    text = (ROOT / "docs" / "reliability.md").read_text()
    defined = {}
    for path in (ROOT / "tests").rglob("test_*.py"):
        for name in re.findall(r"^def (test_\w+)", path.read_text(), re.M):
            defined.setdefault(name, set()).add(path.name)
    named = re.findall(r"`(?:(test_\w+\.py)::)?(test_\w+)`", text)
    assert len(named) > 40
    missing = [f"{file}::{name}" for file, name in named if name not in defined]
    misplaced = [f"{file}::{name}" for file, name in named if file and file not in defined[name]]
    assert missing == [] and misplaced == []
