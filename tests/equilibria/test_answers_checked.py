"""No unchecked answer: every equilibrium verified, the enumerations guarded by size, every
strategy a learner returns checked, and a learner that raises named in one line.

The oracles are independent of the code under test: a brute-force support enumeration and a
linear program written here, and numpy's own tests of a probability vector.
"""

from __future__ import annotations

import json
import pickle
import signal
import textwrap
import warnings
from contextlib import contextmanager
from itertools import combinations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from agents import learner
from analysis import equilibrium
from analysis.equilibrium import nash_conv, nash_equilibria, solve_zero_sum
from analysis.selfplay import Match, play_matches
from nature_game.base.errors import NatureGameError, ParameterError
from nature_game.base.matrix_game import MatrixGame
from nature_game.cli import main

METHODS = ("support_enumeration", "vertex_enumeration", "lemke_howson")
seeds = st.integers(0, 2**32 - 1)


@contextmanager
def deadline(seconds: float):
    """Fail, rather than hang, when the block takes longer than ``seconds``."""

    def expire(signum, frame):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def general_sum(seed: int, m: int, n: int) -> MatrixGame:
    """A random general-sum game: normal payoffs, nondegenerate with probability 1."""
    return MatrixGame(np.random.default_rng(seed).normal(size=(2, m, n)), None, None)


def scaled_nash_conv(game: MatrixGame, row: np.ndarray, col: np.ndarray) -> float:
    """NashConv in the game with each player's payoffs over its largest absolute payoff."""
    scales = np.abs(game.payoffs).max(axis=(1, 2))
    scaled = MatrixGame(game.payoffs / scales[:, None, None], None, None)
    return nash_conv(scaled, row, col).nash_conv


def brute_force_equilibria(game: MatrixGame) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every equilibrium with supports of equal size, pair of supports by pair (the oracle).

    For supports I, J: the column strategy that makes the row player indifferent on I, the row
    strategy that makes the column player indifferent on J (least squares on the stacked
    equations), kept when both are positive on their supports and best responses.
    """
    a, b = game.payoffs
    m, n = game.shape
    found = []
    for k in range(1, min(m, n) + 1):
        for rows in combinations(range(m), k):
            for cols in combinations(range(n), k):
                # y: A[I, J] y - v = 0 and sum y = 1; x: B[I, J]^T x - u = 0 and sum x = 1
                y_system = np.block([[a[np.ix_(rows, cols)], -np.ones((k, 1))], [np.ones(k), 0]])
                x_system = np.block([[b[np.ix_(rows, cols)].T, -np.ones((k, 1))], [np.ones(k), 0]])
                target = np.append(np.zeros(k), 1.0)
                if min(abs(np.linalg.det(y_system)), abs(np.linalg.det(x_system))) < 1e-12:
                    continue
                yv = np.linalg.lstsq(y_system, target, rcond=None)[0]
                xu = np.linalg.lstsq(x_system, target, rcond=None)[0]
                if yv[:k].min() <= 1e-12 or xu[:k].min() <= 1e-12:
                    continue
                y, x = np.zeros(n), np.zeros(m)
                y[list(cols)], x[list(rows)] = yv[:k], xu[:k]
                if (a @ y).max() <= yv[k] + 1e-9 and (x @ b).max() <= xu[k] + 1e-9:
                    found.append((x, y))
    return found


def as_set(profiles) -> set[tuple[float, ...]]:
    return {tuple(np.round(np.concatenate([x, y]), 6)) for x, y in profiles}


def lp_value(matrix: np.ndarray) -> float:
    """The value of the zero-sum game ``matrix`` by an LP of the column player's (the oracle).

    Minimise ``v`` over ``y`` on the simplex with ``A y <= v``.
    """
    m, n = matrix.shape
    result = linprog(
        np.append(np.zeros(n), 1.0),
        A_ub=np.hstack([matrix, -np.ones((m, 1))]),
        b_ub=np.zeros(m),
        A_eq=[np.append(np.ones(n), 0.0)],
        b_eq=[1.0],
        bounds=[(0, None)] * n + [(None, None)],
    )
    assert result.status == 0
    return float(result.x[-1])


def plant(monkeypatch, strategy):
    """Make nashpy's Lemke-Howson answer ``strategy(size)`` for both players, whatever the game.

    Its tableaux turn their vertex into a strategy in ``Tableau.to_strategy``, which the
    lexicographic tableau inherits.
    """
    from nashpy.linalg.tableau import Tableau

    monkeypatch.setattr(
        Tableau,
        "to_strategy",
        lambda self, basic_labels: strategy(len(self._original_basic_labels)),
    )


# -- every equilibrium verified --------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(seeds)
def test_lemke_howson_returns_an_equilibrium_of_random_5x4_games(seed):
    """nashpy 0.0.43 ordered the column strategy by a set's hash order: NashConv 0.09 to 0.26."""
    game = general_sum(seed, 5, 4)
    (found,) = nash_equilibria(game, "lemke_howson")
    assert scaled_nash_conv(game, found.row, found.col) <= 1e-6
    assert found.value == pytest.approx(found.row @ game.row_payoffs @ found.col, abs=1e-9)
    assert as_set([(found.row, found.col)]) <= as_set(brute_force_equilibria(game))


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(1, 4), st.integers(1, 4))
def test_the_enumerations_find_exactly_the_brute_force_equilibria_of_small_games(seed, m, n):
    """nashpy's support enumeration missed an equilibrium in one random game of ten.

    Every equilibrium of a random (nondegenerate) game has supports of equal size, so the
    brute force finds them all; both enumerations must find the same ones, Lemke-Howson one.
    """
    game = general_sum(seed, m, n)
    oracle = as_set(brute_force_equilibria(game))
    assert len(oracle) % 2 == 1  # a nondegenerate game has an odd number
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no degeneracy warning on a nondegenerate game
        for method in ("support_enumeration", "vertex_enumeration"):
            assert as_set((e.row, e.col) for e in nash_equilibria(game, method)) == oracle, method
        (one,) = nash_equilibria(game, "lemke_howson")
    assert as_set([(one.row, one.col)]) <= oracle


@pytest.mark.parametrize(
    "solver", [equilibrium._vertex_enumeration, equilibrium._support_enumeration]
)
def test_the_enumerations_own_answers_are_the_equilibria_before_any_repair(solver):
    """The battle of the sexes' three equilibria, by hand: both pure ones on the diagonal and
    ``(3/5, 2/5)`` against ``(2/5, 3/5)``, as the enumeration yields them (the verification's
    repair would hide a wrong half)."""
    game = MatrixGame(np.stack([[[3, 0], [0, 2]], [[2, 0], [0, 3]]]).astype(float), None, None)
    scaled, _ = equilibrium._scaled(game)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        found = list(solver(*scaled))
    assert all(x.shape == (2,) and y.shape == (2,) for x, y in found)
    expected = [([1.0, 0.0], [1.0, 0.0]), ([0.0, 1.0], [0.0, 1.0]), ([0.6, 0.4], [0.4, 0.6])]
    assert as_set(found) == as_set((np.array(x), np.array(y)) for x, y in expected)
    assert len(found) == 3


def test_support_enumeration_solves_the_other_systems_beside_a_singular_one():
    """The battle of the sexes with column 1 repeated as column 2: of the column supports
    of size 2 against rows {0, 1}, {1, 2} gives a singular system (two equal columns), and
    the others are solved one by one beside it. The five equilibria of equal supports, by
    hand: the three pure ones (row 0 with column 0, row 1 with column 1 or 2) and the
    battle's mixed one, ``(3/5, 2/5)`` against ``(2/5, 3/5)`` on columns {0, 1} or {0, 2};
    the brute force (the oracle above) finds the same."""
    game = MatrixGame(
        np.array([[[3, 0, 0], [0, 2, 2]], [[2, 0, 0], [0, 3, 3]]], dtype=float), None, None
    )
    found = nash_equilibria(game, "support_enumeration")
    expected = [
        ([1, 0], [1, 0, 0]),
        ([0, 1], [0, 1, 0]),
        ([0, 1], [0, 0, 1]),
        ([0.6, 0.4], [0.4, 0.6, 0]),
        ([0.6, 0.4], [0.4, 0, 0.6]),
    ]
    assert as_set((e.row, e.col) for e in found) == as_set(
        (np.array(x, float), np.array(y, float)) for x, y in expected
    )
    assert as_set(brute_force_equilibria(game)) == as_set((e.row, e.col) for e in found)


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 6), st.integers(1, 6))
def test_every_method_gives_the_value_of_a_zero_sum_game(seed, m, n):
    matrix = np.random.default_rng(seed).uniform(-1, 1, size=(m, n))
    game = MatrixGame.zero_sum(matrix)
    value = lp_value(matrix)
    assert solve_zero_sum(game).value == pytest.approx(value, abs=1e-7)
    for method in METHODS:
        for found in nash_equilibria(game, method):
            assert found.value == pytest.approx(value, abs=1e-7), method
            assert scaled_nash_conv(game, found.row, found.col) <= 1e-6, method


def test_the_equilibrium_command_prints_a_verified_lemke_howson_equilibrium(tmp_path, capsys):
    game = general_sum(5, 5, 4)
    path = tmp_path / "game.npz"
    np.savez(path, A=game.row_payoffs, B=game.col_payoffs)
    assert main(["equilibrium", "--payoffs", str(path), "--method", "lemke_howson"]) == 0
    (answer,) = json.loads(capsys.readouterr().out)
    assert scaled_nash_conv(game, np.array(answer["row"]), np.array(answer["col"])) <= 1e-6


def test_a_wrong_answer_from_a_solver_is_caught(monkeypatch, tmp_path, capsys):
    """A solver's answer that no repair makes an equilibrium is refused in one line."""
    game = general_sum(1, 4, 4)
    plant(monkeypatch, lambda size: np.eye(size)[0])
    assert not any(  # the planted answer really is no equilibrium, nor is either half of one
        np.allclose(x, np.eye(4)[0]) or np.allclose(y, np.eye(4)[0])
        for x, y in brute_force_equilibria(game)
    )
    with pytest.raises(NatureGameError, match=r"lemke_howson's answer is not an equilibrium"):
        nash_equilibria(game, "lemke_howson")
    path = tmp_path / "game.npz"
    np.savez(path, A=game.row_payoffs, B=game.col_payoffs)
    assert main(["equilibrium", "--payoffs", str(path), "--method", "lemke_howson"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "NashConv" in err and "tolerance 1e-06" in err and "use support_enumeration" in err


def test_a_column_strategy_in_the_wrong_order_is_repaired():
    """The repair nashpy's Lemke-Howson needs: the row strategy is right, the column's not."""
    game = general_sum(7, 5, 4)
    (truth,) = [e for e in nash_equilibria(game, "vertex_enumeration")][:1]
    rotated = np.roll(truth.col, 1)
    assert scaled_nash_conv(game, truth.row, rotated) > 1e-3
    repaired = equilibrium.verify_equilibrium(game, truth.row, rotated, method="test")
    np.testing.assert_allclose(repaired.col, truth.col, atol=1e-9)
    np.testing.assert_allclose(repaired.row, truth.row, atol=1e-12)


SADDLE = MatrixGame.zero_sum([[3, 1, 4], [1, 0, 2]])  # value 1 at (row 0, column 1)


def test_a_zero_sum_profile_that_is_no_equilibrium_is_refused_word_for_word():
    """Row 1 against column 0 in the game scaled by 4: the row player gains 3/4 - 1/4 by row 0,
    the column player 0 - (-1/4) by column 1, NashConv 3/4; neither half can be completed
    (the value 1 needs row 0 and column 1), and the LP is what to use."""
    with pytest.raises(equilibrium.EquilibriumError) as caught:
        equilibrium.verify_equilibrium(SADDLE, [0.0, 1.0], [1.0, 0.0, 0.0], method="test")
    assert str(caught.value) == (
        "test's answer is not an equilibrium of this 2 x 3 game (NashConv 0.75 in the game "
        "scaled to payoffs in [-1, 1], more than the tolerance 1e-06) and could not be "
        "repaired; use lp instead"
    )


@pytest.mark.parametrize(
    ("row", "col"),
    [
        ([np.nan, 1.0], [1.0, 0.0, 0.0]),  # column 0 is no optimal column: not completed
        ([1.5, -0.5], [1.0, 0.0, 0.0]),  # -0.5 is no rounding to clip
        ([0.0, 0.0], [0.0, 0.0, 0.0]),
        ([None, 1.0], [1.0, 0.0, 0.0]),  # a missing probability
        ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),  # three rows' probabilities in a game of two
    ],
)
def test_a_profile_that_is_no_strategy_is_refused_word_for_word(row, col):
    with pytest.raises(equilibrium.EquilibriumError) as caught:
        equilibrium.verify_equilibrium(SADDLE, row, col, method="test")
    assert str(caught.value) == (
        "test's answer is not an equilibrium of this 2 x 3 game (its strategies are not "
        "probabilities in the game scaled to payoffs in [-1, 1], more than the tolerance "
        "1e-06) and could not be repaired; use lp instead"
    )


@pytest.mark.parametrize(
    ("row", "col"),
    [
        ([2.0, 0.0], [0.0, 2.0, 0.0]),  # renormalised
        ([1 + 1e-7, -1e-7], [0.0, 1.0, 0.0]),  # a negative of rounding clipped
        ([1 + 1e-6, -1e-6], [-1e-6, 1 + 1e-6, 0.0]),  # down to -TOLERANCE itself, both sides
    ],
)
def test_a_strategy_is_renormalised_and_its_rounding_negatives_clipped(row, col):
    """The saddle game's equilibrium is row 0 against column 1, exactly."""
    got = equilibrium.verify_equilibrium(SADDLE, row, col, method="test")
    assert got.row.tolist() == [1.0, 0.0] and got.col.tolist() == [0.0, 1.0, 0.0]


def test_the_row_strategy_given_is_kept_and_the_column_completed_from_it():
    """Row 0 of ``A = [[0, 0, 0], [1, 1, -1]]`` (the column player indifferent everywhere) is
    a best response to ``y`` exactly when ``y_0 + y_1 - y_2 <= 0``: the column 0 given is not
    (row 1 gains 1), and the completion must keep row 1 from doing better, which leaves only
    column 2 among the pure columns. (Row 1 against column 0 is an equilibrium too, the one a
    completion of the column strategy would give: the row strategy comes first.)"""
    game = MatrixGame(np.stack([[[0, 0, 0], [1, 1, -1]], np.zeros((2, 3))]), None, None)
    got = equilibrium.verify_equilibrium(game, [1.0, 0.0], [1.0, 0.0, 0.0], method="test")
    np.testing.assert_array_equal(got.row, [1.0, 0.0])
    assert got.col[2] >= 0.5 and got.value == 0.0


def test_a_profile_within_the_tolerance_itself_is_taken_as_given():
    """One row, ``B = [[-1, 1e-6, 0]]`` (largest payoff 1: scaled as it is): column 2 leaves
    the column player exactly :data:`~analysis.equilibrium.TOLERANCE` to gain by column 1,
    which is within it; the profile is kept, not replaced by column 1."""
    assert equilibrium.TOLERANCE == 1e-6
    game = MatrixGame(np.stack([[[1.0, 1.0, 1.0]], [[-1.0, 1e-6, 0.0]]]), None, None)
    got = equilibrium.verify_equilibrium(game, [1.0], [0.0, 0.0, 1.0])
    assert got.col.tolist() == [0.0, 0.0, 1.0]


def test_an_answer_is_the_solver_s_by_default():
    with pytest.raises(equilibrium.EquilibriumError, match=r"^the solver's answer is not an "):
        equilibrium.verify_equilibrium(SADDLE, [0.0, 1.0], [1.0, 0.0, 0.0])


def test_the_row_strategy_is_completed_from_a_right_column_strategy():
    """The saddle game: row 1 is wrong and no column completes it; column 1 is right, and
    row 0 is completed from it."""
    got = equilibrium.verify_equilibrium(SADDLE, [0.0, 1.0], [0.0, 1.0, 0.0], method="test")
    np.testing.assert_allclose(got.row, [1.0, 0.0], atol=1e-12)
    assert got.col.tolist() == [0.0, 1.0, 0.0] and got.value == pytest.approx(1.0)


def test_a_column_strategy_is_completed_where_the_row_earns_its_least_payoff():
    """``A = -1`` everywhere (the row player's payoff is the scaled game's lowest, -1) and
    ``B = I``: against row 0 the column player must play column 0; ``(0.5, 0.5)`` given is
    completed to it, though ``(0.5, 0.5)`` against ``(0.5, 0.5)`` is an equilibrium too."""
    game = MatrixGame(np.stack([-np.ones((2, 2)), np.eye(2)]), None, None)
    got = equilibrium.verify_equilibrium(game, [1.0, 0.0], [0.5, 0.5], method="test")
    np.testing.assert_array_equal(got.row, [1.0, 0.0])
    np.testing.assert_allclose(got.col, [1.0, 0.0], atol=1e-12)
    assert got.value == -1.0


def test_the_lp_reports_a_value_of_zero_without_a_sign():
    """HiGHS gives rock-paper-scissors and ``[[0]]`` the value -0.0; the answer (and so the
    JSON and the tables) says 0.0."""
    for matrix in ([[0.0]], [[0, -1, 1], [1, 0, -1], [-1, 1, 0]]):
        assert repr(solve_zero_sum(matrix).value) == "0.0"


def test_a_wrong_linear_program_answer_is_caught(monkeypatch):
    game = MatrixGame.zero_sum([[0, -1, 1], [1, 0, -1], [-1, 1, 0]])  # rock-paper-scissors
    monkeypatch.setattr(equilibrium, "_maximin", lambda a: (0.0, np.eye(a.shape[0])[0]))
    # rock against rock: each player gains 1 by paper; neither rock is half of an equilibrium
    with pytest.raises(
        NatureGameError,
        match=r"^the linear program \(lp\)'s answer is not an equilibrium of this 3 x 3 game "
        r"\(NashConv 2 in",
    ):
        solve_zero_sum(game)


def _misreport(monkeypatch, which: int, shift: float) -> None:
    """Make the ``which``-th call of ``_maximin`` (0: the row player's, 1: the column player's)
    report its value ``shift`` too high; its strategy stays right."""
    solve, calls = equilibrium._maximin, []

    def maximin(a):
        value, strategy = solve(a)
        calls.append(a)
        return value + (shift if len(calls) - 1 == which else 0.0), strategy

    monkeypatch.setattr(equilibrium, "_maximin", maximin)


@pytest.mark.parametrize("which", [0, 1])
def test_a_linear_program_value_its_strategies_do_not_earn_is_refused(monkeypatch, which):
    """Rock-paper-scissors' value is 0: a row LP that says 0.5 (its uniform strategy guarantees
    0), or a column LP that says it concedes -0.5, is refused, each alone."""
    game = MatrixGame.zero_sum([[0, -1, 1], [1, 0, -1], [-1, 1, 0]])
    _misreport(monkeypatch, which, 0.5)
    with pytest.raises(NatureGameError, match=r"^the linear program \(lp\) gave the value "):
        solve_zero_sum(game)


def test_a_wrong_linear_program_value_is_refused_in_the_game_s_units(monkeypatch):
    """The saddle game over its scale 4: value 1/4, guaranteed and conceded by row 0 and
    column 1; a row LP that says 1/4 + 1/2 is refused with the values times 4."""
    _misreport(monkeypatch, 0, 0.5)
    with pytest.raises(equilibrium.EquilibriumError) as caught:
        solve_zero_sum(SADDLE)
    assert str(caught.value) == (
        "the linear program (lp) gave the value 3 but its strategies guarantee 1 and concede 1 "
        "on this 2 x 3 game: not the game's value"
    )


@pytest.mark.parametrize("which", [0, 1])
def test_a_linear_program_value_off_by_the_tolerance_is_accepted(monkeypatch, which):
    """The game ``[[0]]``: its strategies guarantee and concede exactly 0, and a value
    :data:`~analysis.equilibrium.TOLERANCE` off is still within it (the bound is inclusive)."""
    _misreport(monkeypatch, which, equilibrium.TOLERANCE)
    eq = solve_zero_sum([[0.0]])
    assert eq.value == (equilibrium.TOLERANCE if which == 0 else 0.0)


def test_the_report_shows_a_verified_equilibrium_of_a_large_general_sum_game():
    """A 30 x 7 game went to nashpy's Lemke-Howson, whose column strategy was misordered."""
    from analysis.reports.tournament import solve_game

    game = general_sum(30, 30, 7)
    with deadline(60):  # nashpy's own Lemke-Howson loop never ends on some games
        solved = solve_game(game)
    assert solved.equilibrium is not None
    assert scaled_nash_conv(game, solved.equilibrium.row, solved.equilibrium.col) <= 1e-6


def test_the_report_shows_no_equilibrium_it_cannot_verify(monkeypatch):
    from analysis.reports.tournament import solve_game

    game = general_sum(3, 16, 16)  # past vertex enumeration's guard: Lemke-Howson
    plant(monkeypatch, lambda size: np.ones(size) / size)
    solved = solve_game(game)
    assert solved.equilibrium is None
    assert "no equilibrium is shown: lemke_howson's answer is not an equilibrium" in (
        solved.describe()
    )


# -- size guards ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "shape", "words"),
    [
        ("support_enumeration", (12, 12), "up to 2,704,155 pairs of supports, past the limit"),
        ("vertex_enumeration", (16, 16), "vertices of a polytope, times its dimension squared"),
    ],
)
def test_an_enumeration_too_large_is_refused_at_once(method, shape, words, tmp_path, capsys):
    """They ran past a minute (and 1.8 GB) on 12 x 12 and 40 x 40 with no word."""
    game = general_sum(0, *shape)
    path = tmp_path / "game.npz"
    np.savez(path, A=game.row_payoffs, B=game.col_payoffs)
    with deadline(5):
        status = main(["equilibrium", "--payoffs", str(path), "--method", method])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and len(err.splitlines()) == 1
    assert f"{method} of this {shape[0]} x {shape[1]} game would take" in err
    assert words in err and "use lemke_howson" in err


@given(st.integers(1, 9), st.integers(1, 9))
def test_the_support_estimate_counts_the_pairs_of_equal_size(m, n):
    pairs = sum(
        1
        for k in range(1, min(m, n) + 1)
        for _ in combinations(range(m), k)
        for _ in combinations(range(n), k)
    )
    assert equilibrium.support_pairs(m, n) == pairs


@pytest.mark.parametrize(
    ("m", "n", "bounds"),
    [
        (1, 4, (2, 5)),  # a segment; a 4-simplex (5 facets, 5 vertices)
        (2, 3, (5, 6)),  # a pentagon; a 3-polytope of 5 facets, 2 k - 4 = 6 vertices
        (4, 4, (20, 20)),  # 4-polytopes of 8 facets: k (k - 3) / 2 = 20
        (3, 5, (12, 20)),  # 2 * 8 - 4; a 5-polytope of 8 facets: 2 C(k - 3, 2) = 20
    ],
)
def test_the_vertex_bound_is_mcmullens_worked_by_hand(m, n, bounds):
    """The upper bound theorem's counts for the simple polytopes of dimension 1 to 5, each
    with ``m + n`` facets (the duals of cyclic polytopes; Ziegler 1995, section 8.4)."""
    assert equilibrium.vertex_bound(m, n) == bounds
    rows, cols = bounds
    assert equilibrium.vertex_work(m, n) == rows * m * m + cols * n * n


@pytest.mark.parametrize("shape", [(1, 3), (3, 1)])
def test_lemke_howson_answers_a_side_of_one_strategy_with_a_best_response(shape):
    """No pivoting: the lone strategy against the other side's best response to it, the
    second strategy (payoffs ``(0, 3, 1)`` for the side that chooses), as the solver yields
    it."""
    chooser = np.array([0.0, 3.0, 1.0]).reshape(shape)
    a, b = (chooser, np.zeros(shape)) if shape[1] == 1 else (np.zeros(shape), chooser)
    game = MatrixGame(np.stack([a, b]), None, None)
    scaled, _ = equilibrium._scaled(game)
    ((x, y),) = list(equilibrium._lemke_howson(*scaled))
    lone, chosen = (x, y) if shape[0] == 1 else (y, x)
    assert lone.tolist() == [1.0] and chosen.tolist() == [0.0, 1.0, 0.0]


@settings(max_examples=20, deadline=None)
@given(seeds, st.integers(2, 7), st.integers(2, 7))
def test_the_vertex_bound_bounds_the_vertices_found(seed, m, n):
    """The upper bound theorem's count is at least the number of vertices Qhull finds."""
    from nashpy.polytope import build_halfspaces, non_trivial_vertices

    a, b = general_sum(seed, m, n).payoffs
    rows = len(list(non_trivial_vertices(build_halfspaces((b - b.min() + 1).T))))
    cols = len(list(non_trivial_vertices(build_halfspaces(a - a.min() + 1))))
    bound_rows, bound_cols = equilibrium.vertex_bound(m, n)
    # the origin is a vertex the bound counts and nashpy leaves out
    assert rows + 1 <= bound_rows and cols + 1 <= bound_cols


# -- huge payoffs -----------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e100, 1e50, 1e16])
def test_payoffs_up_to_the_largest_a_file_holds_are_solved(scale, tmp_path, capsys):
    """HiGHS refuses coefficients of 1e15 and more: a traceback, 'HiGHS Status 2: Model error'.

    1e100 is the largest payoff a payoff file may hold (``MAX_PAYOFF``).
    """
    matrix = np.array([[1.0, -0.5], [-0.25, 0.75]])
    path = tmp_path / "huge.csv"
    path.write_text(
        "\n".join(",".join(repr(float(v * scale)) for v in row) for row in matrix) + "\n"
    )
    assert main(["equilibrium", "--payoffs", str(path)]) == 0
    answer = json.loads(capsys.readouterr().out)
    small = solve_zero_sum(matrix)
    assert answer["value"] == pytest.approx(small.value * scale, rel=1e-9)
    np.testing.assert_allclose(answer["row"], small.row, atol=1e-9)
    np.testing.assert_allclose(answer["col"], small.col, atol=1e-9)


def test_a_failing_linear_program_gives_one_clear_line(monkeypatch, tmp_path, capsys):
    class Failed:
        status, message, x = 4, "Numerical difficulties encountered", None

    monkeypatch.setattr(equilibrium, "linprog", lambda *args, **kwargs: Failed())
    path = tmp_path / "game.csv"
    path.write_text("1,2\n3,4\n")
    assert main(["equilibrium", "--payoffs", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "nature-game: error: the linear program (scipy's HiGHS) failed on this 2 x 2 game: "
        "Numerical difficulties encountered"
    ]


# -- every strategy a learner returns checked -------------------------------------------------


USER_LEARNERS = """
import numpy as np
from agents import Learner


class _Uniform(Learner):
    def __init__(self, *, seed=None):
        super().__init__(seed=seed)

    def _initial(self, valid):
        return {"t": 0}

    def _policy(self, state, valid, out):
        out[...] = valid / valid.sum(axis=1, keepdims=True)
        return out

    def _learn(self, state, gains, played, valid):
        state["t"] += 1


class Raises(_Uniform):
    name = "raises"

    def __init__(self, *, at=10, seed=None):
        super().__init__(seed=seed)
        self.at = at

    def _learn(self, state, gains, played, valid):
        state["t"] += 1
        if state["t"] == self.at:
            raise ValueError(f"my update gave up at round {state['t']}")


class RaisesInInit(_Uniform):
    name = "raises_in_init"

    def __init__(self, *, seed=None):
        super().__init__(seed=seed)
        raise ZeroDivisionError("my __init__ divided by zero")


class Doubles(_Uniform):
    name = "doubles"

    def _policy(self, state, valid, out):
        out[...] = valid / valid.sum(axis=1, keepdims=True) * (2 if state["t"] >= 3 else 1)
        return out


class Negative(_Uniform):
    name = "negative"

    def _policy(self, state, valid, out):
        out[...] = valid / valid.sum(axis=1, keepdims=True)
        if state["t"] >= 2:
            out[:, 0] += 0.5
            out[:, 1] -= 0.5
        return out
"""


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """``mylearners``, a module of the user's learners, importable as ``mylearners:Class``."""
    (tmp_path / "mylearners.py").write_text(textwrap.dedent(USER_LEARNERS))
    monkeypatch.syspath_prepend(str(tmp_path))
    return "mylearners"


@pytest.fixture
def game_file(tmp_path):
    path = tmp_path / "g3.csv"
    path.write_text("1,0,0.5\n0,1,0.2\n0.3,0.1,1\n")
    return path


def tournament(out, payoffs, drivers, natures="hedge", *extra):
    return main(
        ["tournament", "--out", str(out), "--payoffs", str(payoffs), "--iterations", "40",
         "--seeds", "1", "--drivers", drivers, "--natures", natures, "--no-progress",
         "--no-report", *extra]
    )  # fmt: skip


def manifest(out):
    path = out / "tournament.json"
    return json.loads(path.read_text()) if path.exists() else {}


def test_a_learner_returning_nan_is_refused_with_its_name_and_round(tmp_path, game_file, capsys):
    """hedge(eta=1e308) made NaN tables marked complete, then a traceback in the report."""
    out = tmp_path / "run"
    assert tournament(out, game_file, "hedge(eta=1e308),regret_matching") == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "nature-game: error: learner hedge(eta=1e308) (driver): its strategy for round 5 is not "
        "a probability distribution: [nan, nan, nan] (sum nan); every entry must be finite and "
        "non-negative and they must sum to 1, within 1e-09"
    ]
    assert manifest(out).get("complete") is not True


@pytest.mark.parametrize(
    ("entrant", "words"),
    [
        ("mylearners:Doubles", "its strategy for round 4 is not a probability distribution: "
         "[0.667, 0.667, 0.667] (sum 2)"),
        ("mylearners:Negative", "its strategy for round 3 is not a probability distribution: "
         "[0.833, -0.167, 0.333] (sum 1)"),
    ],
)  # fmt: skip
def test_a_user_learner_returning_no_distribution_is_refused(
    entrant, words, user_module, tmp_path, game_file, capsys
):
    out = tmp_path / "run"
    assert tournament(out, game_file, "hedge", entrant) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert err.startswith(f"nature-game: error: learner {entrant} (nature): {words}")
    assert manifest(out).get("complete") is not True


def test_payoffs_past_the_largest_a_game_holds_are_refused():
    """Payoffs from -1e308 to 1e308: the learners' scale overflowed, NaN tables marked complete.

    A game holds payoffs up to 1e100 in size, so no game reaches a learner with a range
    past the largest float; per-round payoffs of a match are checked at play.
    """
    with pytest.raises(NatureGameError, match=r"payoffs must be at most 1e\+100 in size"):
        MatrixGame.zero_sum([[1e308, -1e308], [-1e308, 1e308]])
    game = MatrixGame.zero_sum([[1.0, -1.0], [-1.0, 1.0]])
    rounds = np.full((3, 2, 2), 1e308) * np.array([[1, -1], [-1, 1]])
    players = (learner("hedge"), learner("hedge"))
    with pytest.raises(NatureGameError) as caught:
        match = Match(game, *players, np.random.SeedSequence(0), rounds=rounds)
        play_matches([match], iterations=3)
    assert str(caught.value) == (
        "the per-round payoffs: from -1e+308 to 1e+308, a range wider than the largest float "
        "(1.8e+308): divide the payoffs by a constant (the equilibria and the learners' play "
        "do not change)"
    )


@pytest.mark.parametrize(
    ("command", "entrant", "line"),
    [
        ("tournament", "mylearners:RaisesInInit",
         "learner mylearners:RaisesInInit: constructing it raised ZeroDivisionError: my __init__ "
         "divided by zero"),
        ("tournament", "mylearners:Raises",
         "learner mylearners:Raises (driver): its update at round 10 raised ValueError: my update "
         "gave up at round 10"),
        ("tournament", "mylearners:Raises(at=1)",
         "learner mylearners:Raises(at=1) (driver): its update at round 1 raised ValueError: my "
         "update gave up at round 1"),
        ("selfplay", "mylearners:Raises",
         "learner mylearners:Raises (driver): its update at round 10 raised ValueError: my update "
         "gave up at round 10"),
    ],
)  # fmt: skip
def test_a_user_learner_that_raises_is_named_in_one_line(
    command, entrant, line, user_module, tmp_path, game_file, capsys
):
    """A raw traceback from deep inside the user's class, before."""
    common = ["--out", str(tmp_path / "run"), "--payoffs", str(game_file), "--iterations", "40"]
    if command == "tournament":
        argv = ["tournament", *common, "--seeds", "1", "--drivers", entrant, "--natures", "hedge",
                "--no-progress"]  # fmt: skip
    else:
        argv = ["selfplay", *common, "--driver", entrant, "--nature", "hedge"]
    assert main(argv) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"nature-game: error: {line} (--traceback prints its traceback)"
    ]
    assert main([*argv, "--force", "--traceback"]) == 2
    first, *rest = capsys.readouterr().err.splitlines()
    assert first == f"nature-game: error: {line}"
    assert rest[0] == "Traceback (most recent call last):"
    assert any("mylearners.py" in text for text in rest) and "my " in rest[-1]


def test_a_learner_error_survives_a_worker_process(user_module, tmp_path, game_file, capsys):
    from agents import LearnerError

    error = LearnerError("mylearners:Raises", " raised ValueError: x", where="update", round=3,
                         side="nature", details="Traceback ...")  # fmt: skip
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.entrant, copy.round, copy.side, copy.details, str(copy)) == (
        "mylearners:Raises",
        3,
        "nature",
        "Traceback ...",
        str(error),
    )
    out = tmp_path / "run"
    assert tournament(out, game_file, "mylearners:Raises,hedge", "hedge", "--jobs", "2",
                      "--batch", "1") == 2  # fmt: skip
    assert capsys.readouterr().err.startswith(
        "nature-game: error: learner mylearners:Raises (driver): its update at round 10 raised "
        "ValueError"
    )


def test_the_composition_refuses_a_learner_that_returns_nan():
    """The composition's weights were NaN, silently."""
    from agents import learner
    from nature_game.learning.composition import compose

    rewards = np.random.default_rng(0).random((50, 4))
    with pytest.raises(NatureGameError, match=r"learner hedge\(eta=1e\+308\): its strategy for "
                       r"round \d+ is not a probability distribution"):  # fmt: skip
        compose(rewards, driver=learner("hedge", eta=1e308), seed=np.random.SeedSequence(0))


def test_a_single_learner_is_checked_as_mwal_plays_it(user_module):
    """MWAL and the composition play one learner through reset, strategy and update."""
    from agents import learn_from, learner

    player = learner("mylearners:Doubles").reset(3, payoff_range=(-2.0, 2.0))
    learn_from(player, [0.0, 1.0, -1.0])
    learn_from(player, [0.0, 1.0, -1.0])
    with pytest.raises(NatureGameError, match=r"learner mylearners:Doubles: its strategy for "
                       r"round 4 is not a probability distribution"):  # fmt: skip
        learn_from(player, [0.0, 1.0, -1.0])
    raises = learner("mylearners:Raises", at=2).reset(3)
    learn_from(raises, [0.0, 1.0, 0.5])
    with pytest.raises(NatureGameError, match=r"its update at round 2 raised ValueError"):
        learn_from(raises, [0.0, 1.0, 0.5])


strategies = st.lists(
    st.one_of(st.floats(-1, 1), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e-10, -1e-10])),
    min_size=3,
    max_size=3,
)


@given(st.lists(strategies, min_size=1, max_size=4), st.integers(1, 3), st.booleans())
def test_the_strategy_check_refuses_exactly_what_is_no_distribution(rows, width, normalise):
    from agents.base import STRATEGY_TOLERANCE
    from agents.kernels import first_off_simplex

    strategies = np.array(rows, dtype=np.float64)
    valid = np.zeros_like(strategies, dtype=bool)
    valid[:, :width] = True
    if normalise:  # some rows on the simplex, the rest as drawn
        with np.errstate(all="ignore"):
            good = np.abs(strategies) * valid
            strategies = np.where(
                (good.sum(axis=1) > 0)[:, None], good / good.sum(axis=1, keepdims=True), strategies
            )
    with np.errstate(invalid="ignore"):
        ok = [
            bool(
                np.isfinite(row[mask]).all()
                and (row[mask] >= -STRATEGY_TOLERANCE).all()
                and (row[~mask] == 0).all()
                and abs(row[mask].sum() - 1) <= STRATEGY_TOLERANCE
            )
            for row, mask in zip(strategies, valid, strict=True)
        ]
    expected = ok.index(False) if False in ok else -1
    assert first_off_simplex(strategies, valid, STRATEGY_TOLERANCE) == expected


# -- the refusals word for word, the limit given, and the solvers' paths --------------------


def bimatrix(a, b) -> MatrixGame:
    return MatrixGame(np.array([a, b], dtype=float), None, None)


def test_an_unknown_method_is_refused_in_words_that_name_every_method():
    with pytest.raises(ParameterError) as refused:
        nash_equilibria(MatrixGame.zero_sum(np.eye(2)), "lp")
    assert str(refused.value) == (
        "method must be one of support_enumeration, vertex_enumeration, lemke_howson, not 'lp'"
    )


@pytest.mark.parametrize(
    ("game", "instead"),
    [
        (
            MatrixGame.zero_sum(np.array([[1.0, -1.0], [-1.0, 1.0]])),
            "lemke_howson (one equilibrium) or lp",
        ),
        (bimatrix([[3, 0], [0, 2]], [[2, 0], [0, 3]]), "lemke_howson (one equilibrium)"),
    ],
)
def test_the_limit_given_is_the_size_guard_itself(game, instead):
    """A 2 x 2 game has 5 pairs of supports: taken at a limit of 5, refused at 4 (the limit
    given, not the default), with the LP offered for a zero-sum game only."""
    assert equilibrium.support_pairs(2, 2) == 5
    assert nash_equilibria(game, "support_enumeration", limit=5)
    with pytest.raises(equilibrium.GameTooLargeError) as refused:
        nash_equilibria(game, "support_enumeration", limit=4)
    assert str(refused.value) == (
        "support_enumeration of this 2 x 2 game would take up to 5 pairs of supports, past the "
        f"limit of 4: use {instead} instead"
    )


def yielding(*profiles):
    """A solver that yields ``profiles`` whatever the game (planted for the method's own)."""

    def solver(a, b):
        yield from ((np.asarray(x, float), np.asarray(y, float)) for x, y in profiles)

    return solver


NAN_PROFILE = ([np.nan] * 2, [np.nan] * 3)  # no strategies at all: refused, never repaired


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("payoffs", "instead"),
    [
        (np.array([[[1, 0, 2], [0, 1, 2]], [[-1, 0, -2], [0, -1, -2]]]), "lp"),
        (np.array([[[1, 0, 2], [0, 1, 2]], [[1, 0, 2], [0, 1, 2]]]), "another method"),
    ],
)
def test_a_solver_that_finds_nothing_is_refused_in_one_line(monkeypatch, method, payoffs, instead):
    monkeypatch.setattr(equilibrium, f"_{method}", yielding())
    game = MatrixGame(payoffs.astype(float), None, None)
    with pytest.raises(equilibrium.EquilibriumError) as refused:
        nash_equilibria(game, method)
    assert str(refused.value) == (
        f"{method} found no equilibrium of this 2 x 3 game, which has at least one: the game "
        f"is degenerate; use {instead} instead"
    )


def test_lemke_howson_passes_over_a_refused_answer_for_the_next_verified_one(monkeypatch):
    """The answer of the first path that verifies, though an earlier path's was refused."""
    monkeypatch.setattr(equilibrium, "_lemke_howson", yielding(NAN_PROFILE, ([0, 1], [0, 1, 0])))
    game = bimatrix([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 1, 0]])
    (found,) = nash_equilibria(game, "lemke_howson")
    assert found.row.tolist() == [0.0, 1.0] and found.col.tolist() == [0.0, 1.0, 0.0]


@pytest.mark.parametrize("method", ["support_enumeration", "vertex_enumeration"])
def test_an_enumerations_answer_refused_is_refused_in_the_enumerations_name(monkeypatch, method):
    monkeypatch.setattr(equilibrium, f"_{method}", yielding(NAN_PROFILE))
    game = bimatrix([[1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(equilibrium.EquilibriumError) as refused:
        nash_equilibria(game, method)
    assert str(refused.value).startswith(
        f"{method}'s answer is not an equilibrium of this 2 x 3 game (its strategies are not "
        "probabilities"
    )


def test_only_the_solvers_runtime_warnings_are_silenced(monkeypatch):
    """nashpy's and the pivots' RuntimeWarnings are silenced, nothing else a solver says."""

    def solver(a, b):
        warnings.warn("overflow in the pivots", RuntimeWarning, stacklevel=1)
        warnings.warn("a word from the solver", UserWarning, stacklevel=1)
        yield np.array([1.0, 0.0]), np.array([1.0, 0.0])

    monkeypatch.setattr(equilibrium, "_support_enumeration", solver)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        nash_equilibria(bimatrix([[3, 0], [0, 2]], [[2, 0], [0, 3]]), "support_enumeration")
    assert [(w.category, str(w.message)) for w in said] == [(UserWarning, "a word from the solver")]


def test_vertex_enumeration_finds_every_vertex_equilibrium_of_a_game_with_ties():
    """Row payoffs ``[[2, 1], [1, 1]]``, column payoffs ``[[1, 1], [1, 2]]``: against column
    1 both rows earn 1, and against row 0 both columns earn 1, so row 0 against column 0,
    row 0 against column 1 and row 1 against column 1 are equilibria (and their mixtures
    along the two ties); row 1 against column 0 is not (row 0 earns 2 there). A degenerate
    game: its vertices meet vertices of other label counts (row 0's vertex has three labels),
    so each pair must be found by the full cover test as well as by the look-up; and each
    row strategy is the enumeration's own, not one completed from the column's (row 0 and
    row 1 both answer column 1). nashpy's own vertex enumeration finds the same three."""
    game = bimatrix([[2, 1], [1, 1]], [[1, 1], [1, 2]])
    expected = [([1, 0], [1, 0]), ([1, 0], [0, 1]), ([0, 1], [0, 1])]
    expected = as_set((np.array(x, float), np.array(y, float)) for x, y in expected)
    found = nash_equilibria(game, "vertex_enumeration")
    assert len(found) == 3 and as_set((e.row, e.col) for e in found) == expected
    import nashpy

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert as_set(nashpy.Game(*game.payoffs).vertex_enumeration()) == expected


@pytest.mark.parametrize(
    ("a", "b", "words"),
    [
        # (1, 0, 0) against (1/3, 2/3): supports of 1 and 2, among 3 equilibria
        (
            [[2, 1], [2, 0], [0, 2]],
            [[1, 1], [2, 1], [2, 1]],
            "3 equilibria found, some with supports of unequal size",
        ),
        # four pure equilibria: an even number, every support of size 1
        ([[0, 1, 2], [2, 1, 2]], [[1, 2, 0], [2, 2, 2]], "4 equilibria found"),
    ],
)
def test_a_degenerate_game_is_warned_about_in_words_that_say_why(a, b, words):
    with pytest.warns(equilibrium.DegenerateGameWarning) as said:
        nash_equilibria(bimatrix(a, b), "vertex_enumeration")
    assert [str(w.message) for w in said] == [
        f"the game looks degenerate ({words}): equilibria may be missing or repeated"
    ]


def lemke_howson_paths(game: MatrixGame) -> list[tuple[np.ndarray, np.ndarray]]:
    scaled, _ = equilibrium._scaled(game)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return list(equilibrium._lemke_howson(*scaled))


def test_lemke_howson_follows_a_path_from_every_label_as_nashpy_does():
    """Row payoffs ``[[0, 0, 0], [1, 0, 0]]``, column payoffs ``[[0, 1, 0], [1, 0, 0]]`` (a
    degenerate game: the rows tie against columns 1 and 2). From each initial dropped label
    0 to 4 in turn the path ends where nashpy's own ``lemke_howson(initial_dropped_label=k)``
    ends: row 0 against column 1 from labels 0, 3 and 4, row 1 against column 0 from labels
    1 and 2 (the first pivot is on the tableau where the label is a non-basic variable: the
    row player's for labels 0 and 1, the column player's for 2 to 4). The answer is label
    0's."""
    import nashpy

    game = bimatrix([[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [1, 0, 0]])
    paths = lemke_howson_paths(game)
    assert len(paths) == 5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for label, (x, y) in enumerate(paths):
            expected = nashpy.Game(*game.payoffs).lemke_howson(initial_dropped_label=label)
            assert as_set([(x, y)]) == as_set([expected]), label
    first = ([1.0, 0.0], [0.0, 1.0, 0.0])
    assert as_set(paths[:1]) == as_set([tuple(map(np.array, first))])
    (found,) = nash_equilibria(game, "lemke_howson")
    assert (found.row.tolist(), found.col.tolist()) == first


def test_lemke_howson_pivots_lexicographically_on_a_game_of_ties():
    """The row player's payoffs all 0, the column player's ``[[0, 2], [0, 2]]``: every ratio
    of the pivoting ties. Column 1 is dominant and every row answers it; with the
    lexicographic rule on both tableaux the path from label 0 ends at row 0 against column 1,
    as nashpy's ``lemke_howson(initial_dropped_label=0)`` does. Without it on the row
    player's tableau the pivots lose the basis (NaN) and nothing verifies; without it on the
    column player's the path ends at no vertex (a column strategy of three entries, NaN),
    which only the verification's repair makes an equilibrium, ``(1/2, 1/2)`` against
    column 1."""
    import nashpy

    game = bimatrix([[0, 0], [0, 0]], [[0, 2], [0, 2]])
    (found,) = nash_equilibria(game, "lemke_howson")
    assert found.row.tolist() == [1.0, 0.0] and found.col.tolist() == [0.0, 1.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        x, y = nashpy.Game(*game.payoffs).lemke_howson(initial_dropped_label=0)
    assert x.tolist() == [1.0, 0.0] and y.tolist() == [0.0, 1.0]


def test_lemke_howson_goes_on_to_the_next_label_after_a_path_that_raises(monkeypatch):
    """nashpy raises on some degenerate games (``could not find dropped label``): that path
    yields nothing and the next label's is taken, here label 1's of the battle of the sexes."""
    import nashpy
    import nashpy.linalg

    made = []
    create = nashpy.linalg.create_col_tableau

    def failing_first(payoffs, lexicographic=False):
        made.append(1)
        if len(made) == 1:
            raise ValueError("could not find dropped label")
        return create(payoffs, lexicographic)

    monkeypatch.setattr(nashpy.linalg, "create_col_tableau", failing_first)
    game = bimatrix([[3, 0], [0, 2]], [[2, 0], [0, 3]])
    paths = lemke_howson_paths(game)
    assert len(made) == 4 and len(paths) == 3  # label 0's path raised; labels 1 to 3 ran
    expected = nashpy.Game(*equilibrium._scaled(game)[0]).lemke_howson(initial_dropped_label=1)
    assert as_set(paths[:1]) == as_set([expected])
