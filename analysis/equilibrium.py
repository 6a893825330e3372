"""Equilibria of matrix games, and how far strategies are from one.

* :func:`solve_zero_sum`: the exact equilibrium of a zero-sum game by linear
  programming (scipy's HiGHS): the value and both players' maximin strategies
  (von Neumann's minimax theorem; e.g. Nisan et al., *Algorithmic Game
  Theory*, 2007, section 1.4).
* :func:`nash_equilibria`: the equilibria of a general-sum game through nashpy
  (support enumeration, vertex enumeration or Lemke-Howson), with a warning
  when the game is degenerate.
* :func:`nash_conv` and :func:`exploitability` as OpenSpiel defines them
  (Lanctot et al., "OpenSpiel", arXiv:1908.09453): NashConv is the sum over
  players of what a best response would gain; exploitability is NashConv over
  the number of players. Both are zero exactly at an equilibrium.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from nature_game.errors import ParameterError
from nature_game.metagame import MatrixGame

__all__ = [
    "DegenerateGameWarning",
    "Equilibrium",
    "NashConv",
    "exploitability",
    "nash_conv",
    "nash_equilibria",
    "solve_zero_sum",
]


class DegenerateGameWarning(UserWarning):
    """A game whose equilibria nashpy may miss or repeat (it is degenerate)."""


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium: the row player's value and both mixed strategies.

    Attributes:
        value: the row player's expected payoff.
        row: the row player's strategy, float ``(m,)``.
        col: the column player's strategy, float ``(n,)``.
    """

    value: float
    row: np.ndarray
    col: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """``{"value", "row", "col"}`` with plain floats, for JSON."""
        return {"value": float(self.value), "row": self.row.tolist(), "col": self.col.tolist()}


def _matrix(game: MatrixGame | np.ndarray) -> np.ndarray:
    if isinstance(game, MatrixGame):
        if not game.is_zero_sum:
            raise ParameterError("solve_zero_sum needs a zero-sum game; use nash_equilibria")
        return game.row_payoffs
    a = np.asarray(game, dtype=np.float64)
    if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ParameterError(f"a payoff matrix must be a finite 2-D array, not shape {a.shape}")
    return a


def _maximin(a: np.ndarray) -> tuple[float, np.ndarray]:
    """max_x min_j (x^T a)_j over the simplex, by LP: maximise v, a^T x >= v, sum x = 1, x >= 0."""
    m, n = a.shape
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    upper = np.hstack([-a.T, np.ones((n, 1))])
    equal = np.hstack([np.ones((1, m)), np.zeros((1, 1))])
    result = linprog(
        cost,
        A_ub=upper,
        b_ub=np.zeros(n),
        A_eq=equal,
        b_eq=[1.0],
        bounds=[(0, None)] * m + [(None, None)],
        method="highs",
    )
    if result.status != 0:
        raise RuntimeError(f"the linear program failed: {result.message}")
    x = np.clip(result.x[:m], 0.0, None)
    return float(result.x[-1]), x / x.sum()


def solve_zero_sum(game: MatrixGame | np.ndarray) -> Equilibrium:
    """The exact equilibrium of the zero-sum game whose row player maximises ``A``.

    Args:
        game: a zero-sum :class:`~nature_game.metagame.MatrixGame`, or ``A`` itself.

    Returns:
        The value ``max_x min_y x^T A y`` and maximin strategies of both players.
    """
    a = _matrix(game)
    value, row = _maximin(a)
    minus_value, col = _maximin(-a.T)  # the column player maximises -A^T
    # HiGHS solves to its feasibility tolerances (1e-7): the two values agree to about that
    if not np.isclose(value, -minus_value, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(a).max())):
        raise RuntimeError(f"the two linear programs disagree: {value} and {-minus_value}")
    return Equilibrium(value, row, col)


@dataclass(frozen=True)
class NashConv:
    """NashConv of a strategy profile, and each player's best-response improvement.

    Attributes:
        nash_conv: the sum of the improvements (zero exactly at an equilibrium).
        row_improvement: ``max_i (A y)_i - x^T A y``.
        col_improvement: ``max_j (x^T B)_j - x^T B y``.
    """

    nash_conv: float
    row_improvement: float
    col_improvement: float


def nash_conv(game: MatrixGame, row: np.ndarray, col: np.ndarray) -> NashConv:
    """OpenSpiel's NashConv of the profile ``(row, col)`` in ``game`` (always >= 0)."""
    row, col = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
    m, n = game.shape
    if row.shape != (m,) or col.shape != (n,):
        raise ParameterError(f"strategies must have shapes ({m},) and ({n},)")
    a, b = game.row_payoffs, game.col_payoffs
    row_gain = float((a @ col).max() - row @ a @ col)
    col_gain = float((row @ b).max() - row @ b @ col)
    # a best response never does worse than the strategy itself; only rounding can go below 0
    tolerance = 1e-12 * max(1.0, np.abs(game.payoffs).max())
    if row_gain < -tolerance or col_gain < -tolerance:
        raise RuntimeError(f"a negative best-response improvement: {row_gain}, {col_gain}")
    row_gain, col_gain = max(row_gain, 0.0), max(col_gain, 0.0)
    return NashConv(row_gain + col_gain, row_gain, col_gain)


def exploitability(game: MatrixGame, row: np.ndarray, col: np.ndarray) -> float:
    """OpenSpiel's exploitability: NashConv over the number of players (two)."""
    return nash_conv(game, row, col).nash_conv / 2


def nash_equilibria(game: MatrixGame, method: str = "vertex_enumeration") -> list[Equilibrium]:
    """The equilibria of a (general-sum) game, through nashpy.

    Args:
        game: the game.
        method: ``"vertex_enumeration"`` (the default: nashpy's support
            enumeration, with its tolerance of 1e-16, misses the equilibria of
            some random games), ``"support_enumeration"`` or ``"lemke_howson"``
            (one equilibrium, from the first label).

    Returns:
        Each equilibrium's row value and strategies.

    Warns:
        DegenerateGameWarning: when the game looks degenerate, so that equilibria
            may be missing or repeated: nashpy says so, or an equilibrium's two
            supports differ in size, or the number of equilibria is even (a
            nondegenerate game has an odd number, all with supports of equal
            size: von Stengel, "Computing equilibria for two-person games",
            Handbook of Game Theory 3, 2002, section 3).
    """
    import nashpy

    methods = ("support_enumeration", "vertex_enumeration", "lemke_howson")
    if method not in methods:
        raise ParameterError(f"method must be one of {', '.join(methods)}, not {method!r}")
    nash_game = nashpy.Game(game.row_payoffs, game.col_payoffs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if method == "lemke_howson":
            found = [nash_game.lemke_howson(initial_dropped_label=0)]
        else:
            found = list(getattr(nash_game, method)())
    for warning in caught:
        if issubclass(warning.category, RuntimeWarning) and "degenerate" in str(warning.message):
            warnings.warn(
                "the game is degenerate: its equilibria may be missing or repeated "
                f"({warning.message})",
                DegenerateGameWarning,
                stacklevel=2,
            )
        else:
            warnings.warn_explicit(
                warning.message, warning.category, warning.filename, warning.lineno
            )
    out = []
    for row, col in found:
        row, col = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
        if row.shape != (game.shape[0],) or not np.all(np.isfinite(row)):
            continue  # Lemke-Howson on a degenerate game can return nan
        out.append(Equilibrium(float(row @ game.row_payoffs @ col), row, col))
    unequal = any((e.row > 1e-9).sum() != (e.col > 1e-9).sum() for e in out)
    if unequal or (method != "lemke_howson" and len(out) % 2 == 0):
        warnings.warn(
            f"the game looks degenerate ({len(out)} equilibria found"
            + (", some with supports of unequal size" if unequal else "")
            + "): equilibria may be missing or repeated",
            DegenerateGameWarning,
            stacklevel=2,
        )
    return out
