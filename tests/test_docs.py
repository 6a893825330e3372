"""The examples in the docs run: module doctests and the README's Python."""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

MODULES = [
    "agents.base",
    "nature_game.road",
    "nature_game.engine",
    "nature_game.nature",
    "nature_game.policy",
    "nature_game.rollout",
    "nature_game.gym_env",
    "nature_game.seeding",
    "analysis.stats",
    "scenarios",
]
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", MODULES)
def test_module_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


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
