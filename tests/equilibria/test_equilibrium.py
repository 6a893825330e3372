"""Equilibria, NashConv, payoff files and the estimated meta-game."""

from __future__ import annotations

import json
import re
import warnings

import nashpy
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from support import z_bound

import scenarios
from analysis.equilibrium import (
    DegenerateGameWarning,
    exploitability,
    nash_conv,
    nash_equilibria,
    solve_zero_sum,
)
from nature_game import Expert, RandomDriver, Rules, nature_policy
from nature_game.base.errors import ParameterError
from nature_game.base.matrix_game import MatrixGame, PayoffFileError, parse_payoffs, read_payoffs
from nature_game.cli import main
from nature_game.policies.metagame import estimate

games = st.tuples(st.integers(1, 6), st.integers(1, 6)).flatmap(
    lambda shape: arrays(np.float64, shape, elements=st.floats(-1, 1, allow_subnormal=False))
)


@example(np.array([[4.04e-9, 0.0], [-1.0, 1.0]]))  # the two LPs' values: 4.0e-9 and 2.0e-9
@given(games)
def test_property_lp_equilibrium_is_an_equilibrium(matrix):
    game = MatrixGame.zero_sum(matrix)
    eq = solve_zero_sum(game)
    assert eq.row.min() >= 0 and eq.col.min() >= 0
    np.testing.assert_allclose([eq.row.sum(), eq.col.sum()], 1)
    assert nash_conv(game, eq.row, eq.col).nash_conv < 1e-7
    # the value guarantees: the row strategy earns at least v against every column, and so on
    assert (eq.row @ matrix >= eq.value - 1e-7).all() and (matrix @ eq.col <= eq.value + 1e-7).all()


@settings(max_examples=25)
@given(st.integers(2, 5), st.integers(2, 5), st.integers(0, 2**32 - 1))
def test_property_lp_agrees_with_nashpy_on_random_games(m, n, seed):
    """Random games are non-degenerate with probability 1: one equilibrium, which both must find.

    The oracle is nashpy's vertex enumeration (its support enumeration, with its
    default tolerance of 1e-16, misses equilibria of some random 2x3 games).
    """
    matrix = np.random.default_rng(seed).uniform(-1, 1, size=(m, n))
    eq = solve_zero_sum(matrix)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        found = list(nashpy.Game(matrix).vertex_enumeration())
    assert found, "nashpy found no equilibrium"
    for row, col in found:
        assert row @ matrix @ col == pytest.approx(eq.value, abs=1e-8)
    if len(found) == 1:
        np.testing.assert_allclose(found[0][0], eq.row, atol=1e-7)
        np.testing.assert_allclose(found[0][1], eq.col, atol=1e-7)


def test_known_values():
    # rock-paper-scissors: value 0, uniform; matching pennies; a game with a saddle point
    rps = solve_zero_sum([[0, -1, 1], [1, 0, -1], [-1, 1, 0]])
    assert rps.value == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(rps.row, 1 / 3)
    saddle = solve_zero_sum([[3, 1, 4], [1, 0, 2]])  # row 0 dominates, column 1 is the minimum
    assert saddle.value == pytest.approx(1) and saddle.row.tolist() == [1, 0]
    np.testing.assert_allclose(saddle.col, [0, 1, 0], atol=1e-9)
    biased = solve_zero_sum([[0, -25, 50], [25, 0, -5], [-50, 5, 0]])
    np.testing.assert_allclose(biased.row, [1 / 16, 10 / 16, 5 / 16], atol=1e-9)


def test_a_one_by_one_game_is_solved():
    eq = solve_zero_sum([[2.0]])
    assert (eq.value, eq.row.tolist(), eq.col.tolist()) == (2.0, [1.0], [1.0])


@pytest.mark.parametrize(
    ("matrix", "shape"),
    [
        ([1.0, 2.0], "(2,)"),  # one row
        (np.zeros((0, 3)), "(0, 3)"),  # no strategy
        ([[1.0, np.inf]], "(1, 2)"),
        ([[1.0, None]], "(1, 2)"),  # a missing payoff is NaN, not a Python object
    ],
)
def test_a_payoff_matrix_that_is_no_finite_2d_array_is_refused_in_its_words(matrix, shape):
    with pytest.raises(
        ParameterError,
        match=rf"^a payoff matrix must be a finite 2-D array, not shape {re.escape(shape)}$",
    ):
        solve_zero_sum(matrix)


def test_a_general_sum_game_is_refused_by_the_lp_in_its_words():
    game = MatrixGame(np.stack([[[3, 0], [0, 2]], [[2, 0], [0, 3]]]), None, None)
    with pytest.raises(
        ParameterError, match=r"^solve_zero_sum needs a zero-sum game; use nash_equilibria$"
    ):
        solve_zero_sum(game)


def test_nash_conv_and_exploitability_of_known_profiles():
    game = MatrixGame.zero_sum([[1, -1], [-1, 1]])  # matching pennies
    # playing heads always: the opponent gains 1 by tails, and the row player nothing
    conv = nash_conv(game, np.array([1.0, 0.0]), np.array([0.5, 0.5]))
    assert conv.row_improvement == pytest.approx(0) and conv.col_improvement == pytest.approx(1)
    assert conv.nash_conv == pytest.approx(1)
    assert exploitability(game, np.array([1.0, 0.0]), np.array([0.5, 0.5])) == pytest.approx(0.5)
    assert nash_conv(game, np.array([0.5, 0.5]), np.array([0.5, 0.5])).nash_conv == pytest.approx(0)


@pytest.mark.parametrize(
    ("row", "col"), [([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]), ([1.0, 0.0], [1.0, 0.0])]
)
def test_nash_conv_names_the_shapes_it_needs(row, col):
    game = MatrixGame.zero_sum([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    with pytest.raises(ParameterError, match=r"^strategies must have shapes \(2,\) and \(3,\)$"):
        nash_conv(game, row, col)


@pytest.mark.parametrize(
    ("payoff", "row", "col", "gains"),
    [
        (1000.0, [1.001], [1.0], r"-0\.99999+\d*, 0\.0"),  # 1000 (1 - 1.001): the row's
        (1000.0, [1.0], [0.999], r"0\.0, -1\.0"),  # 1000 (0.999 - 1): the column's
        (1.0, [1 + 1.5e-12], [1.0], r"-1\.4999\d*e-12, 0\.0"),  # past 1e-12 with payoffs of 1
    ],
)
def test_nash_conv_refuses_a_best_response_that_does_worse(payoff, row, col, gains):
    """In the 1 x 1 game ``[[payoff]]`` a strategy of mass above 1 is no distribution, and its
    "best response" (the pure strategy, mass 1) earns less than it: refused beyond rounding,
    1e-12 times the largest payoff (at least 1)."""
    with pytest.raises(RuntimeError, match=rf"^a negative best-response improvement: {gains}$"):
        nash_conv(MatrixGame.zero_sum([[payoff]]), row, col)


def test_nash_conv_clips_a_negative_improvement_of_rounding_to_zero():
    """``1000 (1 - (1 + 1e-13)) = -1e-10``: within 1e-12 times the largest payoff, 1000."""
    conv = nash_conv(MatrixGame.zero_sum([[1000.0]]), [1 + 1e-13], [1.0])
    assert (conv.nash_conv, conv.row_improvement, conv.col_improvement) == (0.0, 0.0, 0.0)


@given(games, st.data())
def test_property_nash_conv_is_never_negative(matrix, data):
    m, n = matrix.shape
    x = np.array(data.draw(st.lists(st.floats(0.01, 1), min_size=m, max_size=m)))
    y = np.array(data.draw(st.lists(st.floats(0.01, 1), min_size=n, max_size=n)))
    assert nash_conv(MatrixGame.zero_sum(matrix), x / x.sum(), y / y.sum()).nash_conv >= 0


def test_general_sum_equilibria_through_nashpy():
    # the battle of the sexes: two pure equilibria and a mixed one
    game = MatrixGame(np.stack([[[3, 0], [0, 2]], [[2, 0], [0, 3]]]), None, None)
    found = nash_equilibria(game)
    assert len(found) == 3
    rows = sorted(tuple(np.round(e.row, 6)) for e in found)
    assert rows == [(0.0, 1.0), (0.6, 0.4), (1.0, 0.0)]
    assert len(nash_equilibria(game, "lemke_howson")) == 1


def test_a_degenerate_game_is_warned_about():
    game = MatrixGame(np.stack([[[1, 1], [1, 1]], [[1, 1], [1, 1]]]), None, None)
    with pytest.warns(DegenerateGameWarning, match="degenerate"):
        nash_equilibria(game)


# -- payoff files ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "1,2\n3,4\n",
        "a,b\n1,2\n3,4\n",
        "driver,a,b\nx,1,2\ny,3,4\n",
        ",a,b\nx,1,2\ny,3,4\n\n",
    ],
)
def test_payoff_files_with_and_without_names(text):
    game = parse_payoffs(text)
    np.testing.assert_array_equal(game.row_payoffs, [[1, 2], [3, 4]])
    assert game.is_zero_sum


def test_names_are_kept(tmp_path):
    game = parse_payoffs("driver,random_lane,none\nR1,-0.5,0\nR2,0.25,-1\n")
    assert game.row_names == ("R1", "R2") and game.col_names == ("random_lane", "none")
    path = tmp_path / "g.csv"
    game.write(path)
    assert read_payoffs(path) == game


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("1,2\n3\n", "line 2, column 2: 1 cell, but line 1 has 2"),
        ("1,2\n3,x\n", "line 2, column 2: 'x' is not a number"),
        ("1,2\n3,nan\n", "line 2, column 2: 'nan' is not a finite number"),
        ("1,inf\n3,4\n", "line 1, column 2: 'inf' is not a finite number"),
        ("", "no payoffs"),
        ("a,b\n", "a line of names but no payoffs"),
        ("a,b,c,d\n1,2\n", "line 2, column 3: 2 cells, but line 1 has 4"),
    ],
)
def test_bad_payoff_files_name_the_line(text, words, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(PayoffFileError, match=words) as caught:
        read_payoffs(path)
    assert str(caught.value).startswith(str(path))


def test_numpy_payoff_files(tmp_path):
    np.save(tmp_path / "a.npy", np.eye(2))
    assert read_payoffs(tmp_path / "a.npy").is_zero_sum
    np.savez(tmp_path / "g.npz", A=np.eye(2), B=np.eye(2))
    assert not read_payoffs(tmp_path / "g.npz").is_zero_sum
    np.savez(tmp_path / "bad.npz", A=np.array([[np.nan]]))
    with pytest.raises(PayoffFileError, match="not a finite number"):
        read_payoffs(tmp_path / "bad.npz")
    with pytest.raises(PayoffFileError, match="no such payoff file"):
        read_payoffs(tmp_path / "none.csv")


def test_matrix_game_equality_respects_the_contents():
    # Axelrod's AsymmetricGame compared .all() of the arrays: almost any two games were equal
    a = MatrixGame.zero_sum([[1, 2], [3, 4]])
    assert a == MatrixGame.zero_sum([[1, 2], [3, 4]])
    assert a != MatrixGame.zero_sum([[1, 2], [3, 5]])
    assert hash(a) == hash(MatrixGame.zero_sum([[1, 2], [3, 4]]))


# -- the command line -----------------------------------------------------------------------------


def test_equilibrium_command_prints_json(tmp_path, capsys):
    path = tmp_path / "A.csv"
    path.write_text("driver,random_lane,none\nR1,-0.5,0\nR2,0.25,-1\n")
    assert main(["equilibrium", "--payoffs", str(path)]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert set(answer) == {"value", "row", "col"}
    # maximin by hand: -0.5 x + 0.25 (1 - x) = -(1 - x)  =>  x = 5/7, value -2/7
    assert answer["value"] == pytest.approx(-2 / 7)
    np.testing.assert_allclose(answer["row"], [5 / 7, 2 / 7])
    np.testing.assert_allclose(answer["col"], [4 / 7, 3 / 7])


def test_equilibrium_command_refuses_bad_files(tmp_path, capsys):
    path = tmp_path / "A.csv"
    path.write_text("1,2\n3\n")
    assert main(["equilibrium", "--payoffs", str(path)]) == 2
    assert "line 2, column 2: 1 cell, but" in capsys.readouterr().err


# -- the estimated meta-game ----------------------------------------------------------------------


def test_estimated_metagame_known_answers():
    """R2 is all paved: with no cars every driver earns 0; cars cost the random driver more."""
    rules = Rules(scenarios.get("R2"))
    game = estimate(
        {"random": RandomDriver(), "expert": Expert()},
        {"none": nature_policy("none"), "two_cars": nature_policy("two_cars")},
        rules,
        games=64,
        steps=100,
        seed=0,
    )
    assert game.row_names == ("random", "expert") and game.col_names == ("none", "two_cars")
    np.testing.assert_array_equal(game.row_payoffs[:, 0], 0.0)
    np.testing.assert_array_equal(game.standard_errors[:, 0], 0.0)
    a = game.row_payoffs
    assert a[0, 1] < a[1, 1] < 0  # the expert dodges
    assert (game.standard_errors[:, 1] > 0).all()
    assert game.is_zero_sum


def test_estimated_metagame_agrees_with_rollouts_within_its_errors():
    from nature_game import rollout

    rules = Rules(scenarios.get("fig4"))
    game = estimate(
        {"random": RandomDriver()},
        {"mixture": nature_policy("mixture")},
        rules,
        games=400,
        steps=100,
        seed=1,
    )
    frame = rollout("random", "mixture", rules, games=400, steps=100, seed=7)
    per_step = (frame["reward"] / frame["steps"]).mean()
    se = np.hypot(game.standard_errors[0, 0], (frame["reward"] / 100).std() / 20)
    # two independent estimates of one mean: their difference within z_bound of 0
    assert abs(game.row_payoffs[0, 0] - per_step) < z_bound(1) * se


def test_metagame_command_writes_the_payoffs_and_their_errors(tmp_path, capsys):
    out = tmp_path / "m.csv"
    assert (
        main(
            [
                "metagame",
                "R3",
                "--drivers",
                "random,expert",
                "--natures",
                "none,mixture",
                "--games",
                "16",
                "--steps",
                "50",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "equilibrium value" in printed
    game = read_payoffs(out)
    se = read_payoffs(tmp_path / "m.se.csv")
    assert game.row_names == ("random", "expert") and game.col_names == ("none", "mixture")
    assert se.shape == game.shape and (se.row_payoffs >= 0).all()
