"""The double oracle over the primitives (nature_game.learning.growth) and ``nature-game grow``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import scenarios
from nature_game import Rules, exact
from nature_game.cli import main
from nature_game.learning.growth import GROWTH_COLUMNS, grow, solve_zero_sum
from nature_game.learning.primitives import Library, load_library, rules_signature
from nature_game.policies.tabular import StateSpace, TabularPolicy

LEGACY_LIBRARY = str(Path(__file__).parents[1] / "data" / "legacy" / "library")


def _weak_library(rules: Rules) -> Library:
    """The uniform driver and one that keeps its lane: a basis nature exploits."""
    space = StateSpace.of(rules)
    stay = np.zeros((space.n_states, 3))
    stay[:, 1] = 1.0
    primitives = {"uniform": TabularPolicy.uniform(space), "stay": TabularPolicy(stay, space)}
    return Library(primitives, {}, rules_signature(rules))


def test_the_meta_game_solver_is_an_lp_with_its_dual():
    """Guards the meta-game's strategies (the duals misread, a sign)."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        payoff = rng.normal(size=(int(rng.integers(1, 6)), int(rng.integers(1, 6))))
        value, x, y = solve_zero_sum(payoff)
        assert (x @ payoff).min() == pytest.approx(value, abs=1e-8)
        assert (payoff @ y).max() == pytest.approx(value, abs=1e-8)


@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_each_round_brackets_the_minimax_value_and_adds_both_responses(budget):
    """Guards the two oracles: the driver's response to nature's mixture is worth at least
    the game's value, the composite against nature's response at most it, and every round
    that does not stop adds one primitive and one nature strategy."""
    rules = Rules(scenarios.get("NARROW"), horizon=2)
    growth = grow(rules, _weak_library(rules), budget=budget, epsilon=1e-3, rounds=2)
    table = growth.table
    assert list(table.columns) == list(GROWTH_COLUMNS)
    game = exact.minimax(rules, budget=budget)
    assert np.allclose(table["minimax"], game.value)
    assert np.all(table["upper"] >= game.value - 1e-6)
    assert np.all(table["value"] <= game.value + 1e-6)
    assert np.allclose(table["exploitability"], game.value - table["value"])
    assert list(table["primitives"]) == [2, 3, 4][: len(table)]
    added = [name for name in table["added_driver"] if name]
    assert list(growth.library.primitives) == ["uniform", "stay", *added]
    # the basis alone is exploitable here, far beyond epsilon
    assert table["exploitability"].iloc[0] > 0.3


def test_growth_stops_at_once_where_the_basis_is_already_optimal():
    """Guards the stopping rule: the exact optimum against the paper's nature on NARROW
    is already a minimax driver at budget 1, so nothing is added."""
    rules = Rules(scenarios.get("NARROW"), horizon=2)
    model = exact.build_model(rules, "mixture")
    best = exact.observation_policy(model, exact.value_iteration(model, gamma=0.9).table)
    library = Library({"NARROW": best}, {}, rules_signature(rules))
    growth = grow(rules, library, budget=1.0, epsilon=1e-3, rounds=3)
    assert growth.converged and len(growth.table) == 1
    assert growth.table["added_driver"].iloc[0] == ""
    assert growth.table["value"].iloc[0] == pytest.approx(growth.table["minimax"].iloc[0], abs=1e-3)


def test_grow_writes_a_library_that_loads_and_its_table(tmp_path, capsys):
    out = tmp_path / "grown"
    argv = ["grow", "NARROW", "--primitives", LEGACY_LIBRARY, "--out", str(out)]
    assert main([*argv, "--rounds", "1", "--budget", "0.5"]) == 0
    printed = capsys.readouterr().out
    assert "exploitability" in printed and "minimax value" in printed
    grown = load_library(out)
    assert grown.names[:2] == ["R1", "R3"] and len(grown.names) in (2, 3)
    table = pd.read_parquet(out / "growth.parquet")
    assert list(table.columns) == list(GROWTH_COLUMNS)
    assert sorted(p.name for p in (out / "natures").iterdir())[0].endswith(".npz")
    nature = exact.TableNature.load(next((out / "natures").iterdir()))
    exact.build_model(Rules(scenarios.get("NARROW")), nature)


def test_grow_refuses_in_one_line(tmp_path, capsys):
    for argv, message in [
        (["--primitives", str(tmp_path / "none")], "no such primitives directory"),
        (["--primitives", LEGACY_LIBRARY, "--epsilon", "-1"], "epsilon"),
    ]:
        assert main(["grow", "NARROW", "--out", str(tmp_path / "out"), *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
