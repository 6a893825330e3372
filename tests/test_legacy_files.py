"""Files written by an earlier nature-game still load and give the same results.

``tests/data/legacy`` holds a primitive library (its policy ``.npz`` files and the
demonstrations it learned from), a composition made with it, and a tournament, all written
by the code before the modules moved into subpackages (its ``README.md`` says how).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from nature_game import TabularPolicy
from nature_game.cli import main

LEGACY = Path(__file__).parent / "data" / "legacy"


def _tables(directory: Path) -> dict[str, pd.DataFrame]:
    return {path.name: pd.read_parquet(path) for path in sorted(directory.glob("*.parquet"))}


def _same_tables(new: Path, old: Path, added: dict[str, str] | None = None) -> None:
    """The tables of ``new`` are those of ``old``, but for the columns ``added`` since.

    ``added``: a table's column that later versions add at its end, NaN where the old
    version had nothing to put (the leaderboard's ``exploitability`` on a payoff file).
    """
    made, kept = _tables(new), _tables(old)
    assert sorted(made) == sorted(kept)
    for name, column in (added or {}).items():
        assert list(made[name].columns)[-1] == column and made[name][column].isna().all()
        made[name] = made[name].drop(columns=column)
    for name in kept:
        pd.testing.assert_frame_equal(made[name], kept[name], check_exact=True, obj=name)


def test_an_old_library_composes_to_the_same_tables(tmp_path):
    # the tables were composed with isolated regions, the only form there was then
    out = tmp_path / "composition"
    argv = ["compose", "fig4", "--primitives", str(LEGACY / "library"), "--quick"]
    argv += ["--regions", "isolated"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    _same_tables(out, LEGACY / "composition")


@pytest.mark.parametrize("name", ["R1", "R3"])
def test_an_old_policy_file_loads_and_writes_back_the_same(name, tmp_path):
    path = LEGACY / "library" / f"{name}.npz"
    policy = TabularPolicy.load(path)
    policy.save(tmp_path / "again.npz")
    with np.load(path) as old, np.load(tmp_path / "again.npz") as new:
        assert sorted(old.files) == sorted(new.files)
        for key in old.files:
            np.testing.assert_array_equal(new[key], old[key])


def test_old_demonstrations_train_the_same_primitive(tmp_path):
    out = tmp_path / "library"
    demonstrations = LEGACY / "library" / "demonstrations.parquet"
    argv = ["train", "--quick", "--roads", "R1", "--demonstrations", str(demonstrations)]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    with np.load(out / "R1.npz") as new, np.load(LEGACY / "library" / "R1.npz") as old:
        for key in old.files:
            np.testing.assert_array_equal(new[key], old[key])


def test_an_old_tournament_is_reported_and_played_again_to_the_same_tables(tmp_path):
    old = tmp_path / "old"
    shutil.copytree(LEGACY / "tournament", old)
    assert main(["report", str(old)]) == 0
    assert (old / "report.html").is_file()
    again = tmp_path / "again"
    shutil.copy(LEGACY / "tournament" / "g.csv", tmp_path / "g.csv")
    argv = [
        "tournament",
        "--payoffs",
        str(tmp_path / "g.csv"),
        "--drivers",
        "hedge,regret_matching",
    ]
    argv += ["--natures", "hedge,fictitious_play", "--seeds", "2", "--iterations", "200"]
    assert main([*argv, "--out", str(again), "--no-progress"]) == 0
    _same_tables(again, LEGACY / "tournament", added={"leaderboard.parquet": "exploitability"})
