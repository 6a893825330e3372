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
def test_the_double_oracle_converges_to_the_minimax_value_where_the_basis_is_exploitable(budget):
    """Guards the growth's convergence (issue 16: "the double oracle's exploitability falls
    to below epsilon on a road of one region where the paper's basis is exploitable ...
    and its final value is within epsilon of the minimax value") and its two oracles in
    every round: the driver's response to nature's restricted mixture is worth at least
    the game's value, the composite against nature's response at most it, the restricted
    game's value between the two, and every round that does not stop adds one primitive
    and one nature strategy. Fails with the composite projected with the uniform action on
    the states nature's mixture does not visit (it stalled at 0.2), or with the meta-game's
    composite (it stalled at 0.16 to 0.26)."""
    rules = Rules(scenarios.get("NARROW"), horizon=2)
    epsilon = 1e-3
    growth = grow(rules, _weak_library(rules), budget=budget, epsilon=epsilon, rounds=8)
    table = growth.table
    assert list(table.columns) == list(GROWTH_COLUMNS)
    game = exact.minimax(rules, budget=budget)
    slack = 1e-6  # the solvers' residuals
    assert np.allclose(table["minimax"], game.value)
    assert np.all(table["upper"] >= game.value - slack)
    assert np.all(table["value"] <= game.value + slack)
    assert np.all(table["restricted_value"] <= table["upper"] + slack)
    assert np.all(table["restricted_value"] >= table["value"] - slack)
    assert np.allclose(table["exploitability"], game.value - table["value"])
    assert list(table["primitives"]) == list(range(2, 2 + len(table)))
    added = [name for name in table["added_driver"] if name]
    assert list(growth.library.primitives) == ["uniform", "stay", *added]
    # the basis alone is exploitable here, far beyond epsilon, and the growth closes it
    assert table["exploitability"].iloc[0] > 0.1
    assert growth.converged and table["exploitability"].iloc[-1] <= epsilon
    assert abs(table["value"].iloc[-1] - game.value) <= epsilon
    # the composite it returns is the last round's, worth what the table says
    response = exact.best_response_nature(rules, growth.composite, budget=budget)
    assert response.value == pytest.approx(table["value"].iloc[-1], abs=slack)
    # the paper's composite of the starting basis, for comparison, is no better
    assert growth.paper["value"] <= game.value + slack
    assert growth.paper["exploitability"] == pytest.approx(game.value - growth.paper["value"])


def test_the_restricted_game_of_every_pure_action_is_the_minimax_game():
    """Guards :func:`~nature_game.exact.minimax.restricted_game` against the minimax solve:
    with the three pure actions as the driver's basis and, for each legal lane set, the
    strategy that spawns it when allowed (no car otherwise), at budget 1, each state's
    restricted game is its minimax game, so the values agree to the residuals."""
    rules = Rules(scenarios.get("R3"), horizon=2)
    game = exact.minimax(rules, budget=1.0)
    model = game.model
    states = model.n_states
    drivers = np.stack([np.tile(np.eye(3)[a], (states, 1)) for a in range(3)])
    allowed = game.nature > 0  # the worst case puts weight only on legal sets
    legal = np.zeros((states, rules.n_lane_sets), dtype=bool)
    successors = model.successors()
    legal[:, : successors.shape[1]] = np.tile(successors >= 0, (states // model.n_configs, 1))
    assert np.all(legal | ~allowed)
    natures = []
    for k in range(successors.shape[1]):
        table = np.zeros((states, rules.n_lane_sets))
        table[:, 0] = 1.0
        table[legal[:, k], 0] = 0.0
        table[legal[:, k], k] = 1.0
        natures.append(table)
    restricted = exact.restricted_game(model, drivers, np.stack(natures), gamma=0.9)
    assert restricted.value == pytest.approx(game.value, abs=restricted.residual + game.residual)
    assert np.abs(restricted.values - game.values).max() <= 10 * (
        restricted.residual + game.residual
    )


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


def test_grow_writes_a_library_that_loads_its_table_and_report(tmp_path, capsys):
    """Guards the command: it plays the library's own game (horizon 2 here, not the
    default 5), writes the grown library, growth.parquet, nature's strategies and a
    report with its two figures."""
    rules = Rules(scenarios.get("NARROW"), horizon=2)
    start = tmp_path / "weak"
    _weak_library(rules).save(start)
    out = tmp_path / "grown"
    argv = ["grow", "NARROW", "--primitives", str(start), "--out", str(out)]
    assert main([*argv, "--rounds", "1", "--budget", "0.5"]) == 0
    printed = capsys.readouterr().out
    assert "exploitability" in printed and "minimax value" in printed
    grown = load_library(out)
    assert sorted(grown.names) == ["grown1", "stay", "uniform"]
    table = pd.read_parquet(out / "growth.parquet")
    assert list(table.columns) == list(GROWTH_COLUMNS) and len(table) == 2
    assert table["minimax"].iloc[0] == pytest.approx(exact.minimax(rules, budget=0.5).value)
    names = sorted(p.name for p in (out / "natures").iterdir())
    assert names == ["nature1.npz", "random_lane.npz", "random_paved_lane.npz", "two_cars.npz"]
    nature = exact.TableNature.load(out / "natures" / "nature1.npz")
    exact.build_model(rules, nature)
    page = (out / "report.html").read_text()
    assert page.count("<img") == 2 and "paper&#x27;s composite" in page


def test_grow_refuses_in_one_line(tmp_path, capsys):
    for argv, message in [
        (["--primitives", str(tmp_path / "none")], "no such primitives directory"),
        (["--primitives", LEGACY_LIBRARY, "--epsilon", "-1"], "epsilon"),
    ]:
        assert main(["grow", "NARROW", "--out", str(tmp_path / "out"), *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
