"""Equilibria of matrix games, each verified before it is returned; NashConv and exploitability.

* :func:`solve_zero_sum`: the exact equilibrium of a zero-sum game by linear
  programming (scipy's HiGHS): the value and both players' maximin strategies
  (von Neumann's minimax theorem; e.g. Nisan et al., *Algorithmic Game
  Theory*, 2007, section 1.4).
* :func:`nash_equilibria`: the equilibria of a general-sum game by support
  enumeration, vertex enumeration (on nashpy's best-response polytopes) or
  Lemke-Howson (nashpy's), with a warning when the game is degenerate.
* :func:`nash_conv` and :func:`exploitability` as OpenSpiel defines them
  (Lanctot et al., "OpenSpiel", arXiv:1908.09453): NashConv is the sum over
  players of what a best response would gain; exploitability is NashConv over
  the number of players. Both are zero exactly at an equilibrium.

**Every answer is verified** (:func:`verify_equilibrium`) before it is
returned: its strategies must be probability distributions and its NashConv at
most :data:`TOLERANCE` in the game *scaled* so that each player's largest
absolute payoff is 1 (an equilibrium of a game is one of the game with each
player's payoffs multiplied by a positive number, so the scaled game has the
same equilibria; the tolerance is relative to the payoffs' scale). An answer
that fails is repaired where it can be (a strategy renormalised; one side's
strategy completed from the other's by a linear program; Lemke-Howson from
another starting label), else refused with an :class:`EquilibriumError`: an
unverified equilibrium is never returned. The solvers themselves work on the
scaled game, so payoffs near the largest float (1e308) are solved as well as
payoffs near 1.

**Size guards.** Support and vertex enumeration take time exponential in the
game's size; the work is estimated from the shape first (:func:`support_pairs`,
:func:`vertex_work`) and a game past :data:`SUPPORT_PAIRS_LIMIT` or
:data:`VERTEX_WORK_LIMIT` is refused at once with a :class:`GameTooLargeError` that
says the size, the limit and what to use instead (Lemke-Howson, or the LP for a
zero-sum game). ``docs/tournaments.md`` gives the times measured for the limits.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import combinations, cycle, islice

import numpy as np
from scipy.optimize import linprog

from nature_game.base.errors import NatureGameError, ParameterError
from nature_game.base.matrix_game import MatrixGame

__all__ = [
    "LEMKE_HOWSON_PIVOTS",
    "METHODS",
    "SUPPORT_PAIRS_LIMIT",
    "TOLERANCE",
    "VERTEX_WORK_LIMIT",
    "DegenerateGameWarning",
    "Equilibrium",
    "EquilibriumError",
    "GameTooLargeError",
    "NashConv",
    "exploitability",
    "nash_conv",
    "nash_equilibria",
    "solve_zero_sum",
    "support_pairs",
    "verify_equilibrium",
    "vertex_bound",
    "vertex_work",
]

#: The largest NashConv an answer may have in the game scaled so that each player's largest
#: absolute payoff is 1. HiGHS solves to feasibility tolerances of 1e-7, which bound the LP
#: answer's NashConv by 4e-7 (measured: at most 2e-10 on 200 random games up to 120 x 120);
#: nashpy's vertices are exact to rounding (about 1e-15). The errors this catches are far
#: larger: Lemke-Howson's misordered strategies had NashConv 0.09 to 0.26.
TOLERANCE = 1e-6
#: The general-sum methods.
METHODS = ("support_enumeration", "vertex_enumeration", "lemke_howson")
#: Support enumeration visits every pair of supports of equal size, ``C(m + n, m) - 1`` of
#: them (:func:`support_pairs`): at most this many (about 4 microseconds a pair here: 11 x 11,
#: 705,431 pairs, 2.3 s; 12 x 12, 2,704,155 pairs, 11 s, is refused).
SUPPORT_PAIRS_LIMIT = 1_000_000
#: Vertex enumeration finds every vertex of both best-response polytopes with Qhull, whose
#: time per vertex grows with the square of the dimension (3e-8 to 7.5e-8 s per vertex and
#: dimension squared here): at most this much work (:func:`vertex_work`; 13 x 13, 1.8e7,
#: 0.7 s; 4 x 40, 3.1e7, 1.5 s; 14 x 14, 6.1e7, and 3 x 80, 1.5e8 and 9 s, are refused).
VERTEX_WORK_LIMIT = 50_000_000
#: The most pivots of one Lemke-Howson path (from one initial label), per strategy of the
#: game, before the path is given up: nashpy's pivoting cycles on some games.
LEMKE_HOWSON_PIVOTS = 20
_SUPPORT_TOLERANCE = 1e-9  # a probability above this is in a support (scale-free)
_BLOCK = 16_384  # support enumeration's column supports solved at once (memory: 16 MB at k = 10)


class DegenerateGameWarning(UserWarning):
    """A game whose equilibria may be missed or repeated (it is degenerate)."""


class EquilibriumError(NatureGameError, RuntimeError):
    """A solver's answer that is not an equilibrium and could not be repaired, or a failed solver.

    The message says which method, how far its answer is from an equilibrium (its NashConv
    against :data:`TOLERANCE`) and what to use instead.
    """


class GameTooLargeError(NatureGameError, ValueError):
    """A game too large for the enumeration asked for: its size, the limit, what to use instead."""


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


# -- NashConv ------------------------------------------------------------------------------------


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


def _improvements(a: np.ndarray, b: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Each player's best-response improvement ``(row, col)`` in ``(a, b)`` (may round below 0)."""
    against_col, against_row = a @ col, row @ b
    return np.array([against_col.max() - row @ against_col, against_row.max() - against_row @ col])


def nash_conv(game: MatrixGame, row: np.ndarray, col: np.ndarray) -> NashConv:
    """OpenSpiel's NashConv of the profile ``(row, col)`` in ``game`` (always >= 0)."""
    row, col = np.asarray(row, dtype=np.float64), np.asarray(col, dtype=np.float64)
    m, n = game.shape
    if row.shape != (m,) or col.shape != (n,):
        raise ParameterError(f"strategies must have shapes ({m},) and ({n},)")
    row_gain, col_gain = (float(g) for g in _improvements(*game.payoffs, row, col))
    # a best response never does worse than the strategy itself; only rounding can go below 0
    tolerance = 1e-12 * max(1.0, np.abs(game.payoffs).max())
    if row_gain < -tolerance or col_gain < -tolerance:
        raise RuntimeError(f"a negative best-response improvement: {row_gain}, {col_gain}")
    row_gain, col_gain = max(row_gain, 0.0), max(col_gain, 0.0)
    return NashConv(row_gain + col_gain, row_gain, col_gain)


def exploitability(game: MatrixGame, row: np.ndarray, col: np.ndarray) -> float:
    """OpenSpiel's exploitability: NashConv over the number of players (two)."""
    return nash_conv(game, row, col).nash_conv / 2


# -- verification --------------------------------------------------------------------------------


def _scaled(game: MatrixGame) -> tuple[np.ndarray, np.ndarray]:
    """The game's payoffs with each player's divided by its largest absolute payoff, and those.

    Returns ``(payoffs (2, m, n) in [-1, 1], scales (2,))``; a player whose payoffs are all
    zero has scale 1.
    """
    scales = np.abs(game.payoffs).max(axis=(1, 2))
    scales[scales == 0] = 1.0
    return game.payoffs / scales[:, None, None], scales


def _distribution(strategy: object, size: int) -> np.ndarray | None:
    """``strategy`` as a probability vector (tiny negatives clipped, renormalised), or None.

    None when it is not ``size`` finite numbers, has an entry below ``-TOLERANCE``, or sums
    to nothing.
    """
    try:
        p = np.asarray(strategy, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if p.shape != (size,) or not np.isfinite(p).all() or p.min() < -TOLERANCE:
        return None
    p = np.clip(p, 0.0, None)
    total = p.sum()
    return p / total if total > 0 else None


def _partner(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> np.ndarray | None:
    """A column strategy ``y`` that makes ``(x, y)`` an equilibrium of ``(a, b)``, or None.

    By linear programming over the column player's best responses ``J`` to ``x``: ``y >= 0``
    on ``J`` (0 elsewhere), ``sum y = 1`` and ``(a y)_i = v`` on ``x``'s support, ``<= v``
    off it (so that ``x`` is a best response to ``y``). Feasible exactly when ``x`` is the
    row strategy of an equilibrium (up to the tolerance in ``J``).
    """
    against = x @ b
    best = np.flatnonzero(against >= against.max() - TOLERANCE)
    support = x > _SUPPORT_TOLERANCE
    k = len(best)
    block = np.hstack([a[:, best], -np.ones((a.shape[0], 1))])  # (a y)_i - v
    equal = np.vstack([block[support], np.append(np.ones(k), 0.0)])
    b_equal = np.append(np.zeros(int(support.sum())), 1.0)
    outside = block[~support]
    result = linprog(
        np.zeros(k + 1),
        A_ub=outside if len(outside) else None,
        b_ub=np.zeros(len(outside)) if len(outside) else None,
        A_eq=equal,
        b_eq=b_equal,
        bounds=[(0, None)] * k + [(None, None)],
        method="highs",
    )
    if result.status != 0:
        return None
    y = np.zeros(a.shape[1])
    y[best] = result.x[:k]
    return _distribution(y, a.shape[1])


def _repair(scaled: np.ndarray, row: object, col: object) -> tuple[np.ndarray, np.ndarray, float]:
    """The best of ``(row, col)`` and its repairs in the scaled game, with its scaled NashConv.

    Tried in order, the first within :data:`TOLERANCE` kept: the strategies as given (tiny
    negatives clipped, renormalised); ``row`` with the column strategy completed from it
    (:func:`_partner`); ``col`` with the row strategy completed from it. Returns the one of
    least NashConv when none is within (``inf`` when neither is a strategy).
    """
    a, b = scaled
    m, n = a.shape
    x, y = _distribution(row, m), _distribution(col, n)
    best: tuple[np.ndarray, np.ndarray, float] = (np.full(m, np.nan), np.full(n, np.nan), np.inf)

    def candidates() -> Iterator[tuple[np.ndarray | None, np.ndarray | None]]:
        yield x, y
        if x is not None:
            yield x, _partner(a, b, x)
        if y is not None:
            yield _partner(b.T, a.T, y), y

    for p, q in candidates():
        if p is None or q is None:
            continue
        conv = float(np.maximum(_improvements(a, b, p, q), 0.0).sum())
        if conv < best[2]:
            best = (p, q, conv)
        if conv <= TOLERANCE:
            break
    return best


def verify_equilibrium(
    game: MatrixGame, row: object, col: object, *, method: str = "the solver"
) -> Equilibrium:
    """``(row, col)`` as a checked :class:`Equilibrium` of ``game``, repaired if need be.

    The profile passes when both are probability distributions and its NashConv in the
    scaled game (each player's payoffs over its largest absolute payoff) is at most
    :data:`TOLERANCE`; one that fails is repaired where it can be (see :func:`_repair`).

    Args:
        game: the game.
        row: the row strategy an algorithm returned.
        col: the column strategy it returned.
        method: the algorithm, for the message.

    Raises:
        EquilibriumError: when neither the profile nor a repair of it is an equilibrium.
    """
    scaled, scales = _scaled(game)
    x, y, conv = _repair(scaled, row, col)
    if conv > TOLERANCE:
        raise EquilibriumError(_refusal(method, conv, game))
    return Equilibrium(float(x @ scaled[0] @ y) * float(scales[0]) + 0.0, x, y)


def _refusal(method: str, conv: float, game: MatrixGame) -> str:
    """One line: the answer is not an equilibrium, by how much, and what to use instead."""
    far = "its strategies are not probabilities" if math.isinf(conv) else f"NashConv {conv:.3g}"
    other = "lp" if game.is_zero_sum else "support_enumeration or vertex_enumeration"
    return (
        f"{method}'s answer is not an equilibrium of this {game.shape[0]} x {game.shape[1]} game "
        f"({far} in the game scaled to payoffs in [-1, 1], more than the tolerance "
        f"{TOLERANCE:g}) and could not be repaired; use {other} instead"
    )


# -- zero-sum games: linear programming ----------------------------------------------------------


def _zero_sum_game(game: MatrixGame | np.ndarray) -> MatrixGame:
    if isinstance(game, MatrixGame):
        if not game.is_zero_sum:
            raise ParameterError("solve_zero_sum needs a zero-sum game; use nash_equilibria")
        return game
    a = np.asarray(game, dtype=np.float64)
    if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ParameterError(f"a payoff matrix must be a finite 2-D array, not shape {a.shape}")
    return MatrixGame.zero_sum(a)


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
        raise EquilibriumError(
            f"the linear program (scipy's HiGHS) failed on this {m} x {n} game: {result.message}"
        )
    x = np.clip(result.x[:m], 0.0, None)
    return float(result.x[-1]), x / x.sum()


def solve_zero_sum(game: MatrixGame | np.ndarray) -> Equilibrium:
    """The exact equilibrium of the zero-sum game whose row player maximises ``A``, verified.

    Both linear programs are solved on ``A`` over its largest absolute payoff (so HiGHS, which
    refuses coefficients of 1e15 and more, solves games up to the largest float). The answer
    is checked like every other (:func:`verify_equilibrium`), and so is its value: the row
    strategy earns at least ``v`` against every column, and the column strategy concedes at
    most ``v`` to every row, both within :data:`TOLERANCE` of the payoffs' scale.

    Args:
        game: a zero-sum :class:`~nature_game.base.matrix_game.MatrixGame`, or ``A`` itself.

    Returns:
        The value ``max_x min_y x^T A y`` and maximin strategies of both players.

    Raises:
        EquilibriumError: when HiGHS fails, or its answer is not an equilibrium.
    """
    game = _zero_sum_game(game)
    (a, _), scales = _scaled(game)
    value, row = _maximin(a)
    minus_value, col = _maximin(-a.T)  # the column player maximises -A^T
    checked = verify_equilibrium(game, row, col, method="the linear program (lp)")
    guaranteed, conceded = float((row @ a).min()), float((a @ col).max())
    if not (guaranteed >= value - TOLERANCE and conceded <= -minus_value + TOLERANCE):
        raise EquilibriumError(
            f"the linear program (lp) gave the value {value * scales[0]:.6g} but its strategies "
            f"guarantee {guaranteed * scales[0]:.6g} and concede {conceded * scales[0]:.6g} on "
            f"this {a.shape[0]} x {a.shape[1]} game: not the game's value"
        )
    return Equilibrium(value * float(scales[0]) + 0.0, checked.row, checked.col)


# -- general-sum games ---------------------------------------------------------------------------


def support_pairs(m: int, n: int) -> int:
    """How many pairs of supports support enumeration visits: those of equal size.

    ``sum_k C(m, k) C(n, k) = C(m + n, m) - 1`` (Vandermonde's identity).
    """
    return math.comb(m + n, m) - 1


def vertex_bound(m: int, n: int) -> tuple[int, int]:
    """The most vertices each best-response polytope of an ``m x n`` game can have.

    The row player's polytope ``{x in R^m : x >= 0, B^T x <= 1}`` has ``m + n`` facets in
    dimension ``m``, the column player's in dimension ``n``; by McMullen's upper bound
    theorem a ``d``-polytope with ``k`` facets has at most ``C(k - ceil(d/2), floor(d/2)) +
    C(k - floor(d/2) - 1, ceil(d/2) - 1)`` vertices (Ziegler, *Lectures on Polytopes*,
    1995, section 8.4).

    Returns:
        The row player's polytope's bound and the column player's.
    """

    def bound(d: int, k: int) -> int:
        return math.comb(k - (d + 1) // 2, d // 2) + math.comb(k - d // 2 - 1, (d + 1) // 2 - 1)

    return bound(m, m + n), bound(n, m + n)


def vertex_work(m: int, n: int) -> int:
    """The most work of finding both best-response polytopes' vertices: vertices x dimension^2.

    For each polytope, the upper bound theorem's count of its vertices (:func:`vertex_bound`)
    times its dimension squared (Qhull's time per vertex), summed.
    """
    rows, cols = vertex_bound(m, n)
    return rows * m * m + cols * n * n


def _check_size(game: MatrixGame, method: str, limit: int | None) -> None:
    """Refuse, before any work, a game too large for ``method`` (see the module docstring)."""
    m, n = game.shape
    if method == "support_enumeration":
        work, limit = support_pairs(m, n), limit or SUPPORT_PAIRS_LIMIT
        what = f"up to {work:,} pairs of supports"
    elif method == "vertex_enumeration":
        work, limit = vertex_work(m, n), limit or VERTEX_WORK_LIMIT
        what = (
            f"up to {work:.2g} steps (up to {max(vertex_bound(m, n)):,} vertices of a "
            f"polytope, times its dimension squared)"
        )
    else:
        return
    if work > limit:
        other = "lemke_howson (one equilibrium)" + (" or lp" if game.is_zero_sum else "")
        raise GameTooLargeError(
            f"{method} of this {m} x {n} game would take {what}, past the limit of "
            f"{limit:,}: use {other} instead"
        )


def _support_enumeration(a: np.ndarray, b: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Every equilibrium whose two supports have equal size (all of a nondegenerate game's).

    For supports ``I`` (rows) and ``J`` (columns) of size ``k``: ``y`` on ``J`` makes the row
    player indifferent on ``I`` (``a[I, J] y = v``, ``sum y = 1``) and ``x`` on ``I`` the
    column player on ``J``; the pair is an equilibrium when both are positive on their
    supports and no pure strategy does better than ``v`` (and ``u``). The systems of one
    ``I`` against every ``J`` are solved together (Nisan et al. 2007, algorithm 3.4;
    tolerances in the scaled game).
    """
    m, n = a.shape
    for k in range(1, min(m, n) + 1):
        every = combinations(range(n), k)
        while (columns := np.array(list(islice(every, _BLOCK)), dtype=np.int64)).size:
            columns = columns.reshape(-1, k)
            rhs = np.zeros((len(columns), k + 1, 1))
            rhs[:, k] = 1.0
            for rows in combinations(range(m), k):
                rows = list(rows)
                sub_a = a[rows][:, columns].transpose(1, 0, 2)  # (P, k, k): a[I, J]
                sub_b = b[rows][:, columns].transpose(1, 2, 0)  # (P, k, k): b[I, J]^T
                y, v = _indifference(sub_a, rhs)
                x, u = _indifference(sub_b, rhs)
                ok = (y > _SUPPORT_TOLERANCE).all(axis=1) & (x > _SUPPORT_TOLERANCE).all(axis=1)
                for p in np.flatnonzero(ok):
                    full_y, full_x = np.zeros(n), np.zeros(m)
                    full_y[columns[p]], full_x[rows] = y[p], x[p]
                    if (a @ full_y).max() <= v[p] + _SUPPORT_TOLERANCE and (full_x @ b).max() <= u[
                        p
                    ] + _SUPPORT_TOLERANCE:
                        yield full_x, full_y


def _indifference(sub: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve ``[[sub, -1], [1, 0]] [p; v] = [0; 1]`` for every stacked ``sub`` ``(P, k, k)``.

    Returns ``p`` ``(P, k)`` and ``v`` ``(P,)``; a singular system (a degenerate game) gives
    NaN, which no support test passes.
    """
    count, k, _ = sub.shape
    system = np.zeros((count, k + 1, k + 1))
    system[:, :k, :k] = sub
    system[:, :k, k] = -1.0
    system[:, k, :k] = 1.0
    try:
        solved = np.linalg.solve(system, rhs)[:, :, 0]
    except np.linalg.LinAlgError:  # one singular system: solve them one by one
        solved = np.full((count, k + 1), np.nan)
        for i in range(count):
            with contextlib.suppress(np.linalg.LinAlgError):
                solved[i] = np.linalg.solve(system[i], rhs[i])[:, 0]
    return solved[:, :k], solved[:, k]


def _vertex_enumeration(a: np.ndarray, b: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Every fully labelled pair of vertices of the two best-response polytopes, normalised.

    nashpy's algorithm (Nisan et al. 2007, algorithm 3.5) on its polytopes
    (``nashpy.polytope.build_halfspaces``), their vertices by scipy's Qhull and their labels
    by ``np.isclose`` of the facets' equations, as nashpy finds them; but each polytope's
    vertices are found once (nashpy finds the column player's again for every vertex of the
    row player's) and paired by their labels: a row vertex with exactly ``m`` labels is
    fully labelled with exactly the column vertices whose ``n`` labels are the rest (looked
    up), and a vertex with another number of labels (a degenerate one) is tested against
    every vertex of the other polytope. The payoffs are shifted to ``[1, 3]`` first
    (equilibria do not change), so both polytopes are bounded.
    """
    from nashpy.polytope import build_halfspaces, find_feasible_point  # lazy: 0.8 s to import
    from scipy.spatial import HalfspaceIntersection  # lazy: Qhull, for vertex enumeration only

    m, n = a.shape

    def vertices(matrix: np.ndarray, shift: int) -> tuple[np.ndarray, np.ndarray]:
        """The polytope's vertices but the origin ``(V, d)``, and their labels ``(V, m + n)``.

        A vertex's labels are the facets it lies on; facet ``l`` is label ``(l + shift) mod
        (m + n)``: the row player's polytope lists the column player's strategies first.
        """
        halfspaces = build_halfspaces(matrix)
        if matrix.shape[1] == 1:  # a segment [0, 1 / max]: Qhull needs two dimensions
            points = np.array([[1.0 / matrix.max()]])
        else:
            hull = HalfspaceIntersection(halfspaces, find_feasible_point(halfspaces))
            points = hull.intersections
        points = points[np.isfinite(points).all(axis=1) & ~np.isclose(points, 0).all(axis=1)]
        on = np.isclose(points @ halfspaces[:, :-1].T, -halfspaces[:, -1])
        return points, np.roll(on, shift, axis=1)

    rows, row_labels = vertices((b - b.min() + 1).T, m)
    cols, col_labels = vertices(a - a.min() + 1, 0)
    simple_col = col_labels.sum(axis=1) == n
    by_labels: dict[bytes, list[int]] = {}
    for j in np.flatnonzero(simple_col):
        by_labels.setdefault(np.packbits(col_labels[j]).tobytes(), []).append(int(j))
    other_cols = np.flatnonzero(~simple_col)
    for i, labels in enumerate(row_labels):
        if labels.sum() == m:
            partners = by_labels.get(np.packbits(~labels).tobytes(), [])
            candidates = other_cols
        else:
            partners, candidates = [], np.arange(len(cols))
        covered = (labels | col_labels[candidates]).all(axis=1)
        for j in sorted([*partners, *candidates[covered].tolist()]):
            yield rows[i] / rows[i].sum(), cols[j] / cols[j].sum()


def _lemke_howson(a: np.ndarray, b: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Lemke-Howson on nashpy's tableaux from each initial dropped label in turn, 0 first.

    nashpy's algorithm (``nashpy.algorithms.lemke_howson``: Nisan et al. 2007, algorithm
    3.6, lexicographic pivoting), driven here: nashpy's integer pivoting multiplies the rows
    of its tableaux and never divides them (Bareiss's division is missing), so their entries
    grow with every pivot until they overflow, and its loop then never ends (a random 30 x 7
    game); here each row is rescaled after every pivot. A path is also given up after
    :data:`LEMKE_HOWSON_PIVOTS` times ``m + n`` pivots, and a side with one strategy needs
    no pivoting (nashpy's loop never ends on every ``m x 1`` game tried): the other side
    plays a best response.

    nashpy 0.0.43 returns the column strategy's entries in the order in which a Python set
    of the column labels ``m .. m + n - 1`` iterates (``Tableau.to_strategy``), which is not
    their order when the labels wrap around the set's hash table (``m = 5, n = 4``: 8, 5,
    6, 7): the row strategy is right, and :func:`verify_equilibrium` completes the column
    strategy from it. A path that fails (too long, nashpy raises, or NaN on a degenerate
    game) yields nothing.
    """
    from nashpy.linalg import create_col_tableau, create_row_tableau  # lazy: 0.8 s to import

    m, n = a.shape
    if m == 1 or n == 1:
        yield (
            (np.ones(1), np.eye(n)[int(np.argmax(b[0]))])
            if m == 1
            else (
                np.eye(m)[int(np.argmax(a[:, 0]))],
                np.ones(1),
            )
        )
        return
    for label in range(m + n):
        try:
            col_tableau, row_tableau = create_col_tableau(a, True), create_row_tableau(b, True)
            order = (row_tableau, col_tableau)
            tableaux = cycle(order if label in row_tableau.non_basic_variables else order[::-1])
            entering = label
            for _ in range(LEMKE_HOWSON_PIVOTS * (m + n)):
                tableau = next(tableaux)
                entering = tableau.pivot_and_drop_label(entering)
                # each row to a largest entry of 1: nashpy's integer pivoting multiplies rows
                # and never divides, so its entries grow until they overflow to inf and NaN;
                # a row's scale changes no ratio the pivoting compares, nor the strategies
                tableau._tableau /= np.abs(tableau._tableau).max(axis=1, keepdims=True)
                labels = col_tableau.non_basic_variables | row_tableau.non_basic_variables
                if labels == col_tableau.labels:  # fully labelled: an equilibrium
                    yield (
                        row_tableau.to_strategy(col_tableau.non_basic_variables),
                        col_tableau.to_strategy(row_tableau.non_basic_variables),
                    )
                    break
        except (ValueError, KeyError, ZeroDivisionError, np.linalg.LinAlgError):
            continue


def nash_equilibria(
    game: MatrixGame, method: str = "vertex_enumeration", *, limit: int | None = None
) -> list[Equilibrium]:
    """The equilibria of a (general-sum) game, each verified (:func:`verify_equilibrium`).

    Args:
        game: the game.
        method: ``"vertex_enumeration"`` (the default), ``"support_enumeration"`` (both: every
            equilibrium of a nondegenerate game) or ``"lemke_howson"`` (one equilibrium: the
            first verified one from initial dropped labels 0, 1, ...).
        limit: the enumerations' size guard (default :data:`SUPPORT_PAIRS_LIMIT` or
            :data:`VERTEX_WORK_LIMIT`).

    Returns:
        Each equilibrium's row value and strategies.

    Raises:
        GameTooLargeError: an enumeration past its limit, before any work.
        EquilibriumError: an answer that is not an equilibrium and cannot be repaired, or
            none found (every finite game has one: Nash 1951).

    Warns:
        DegenerateGameWarning: when the game looks degenerate, so that equilibria
            may be missing or repeated: an equilibrium's two supports differ in size,
            or the number of equilibria is even (a nondegenerate game has an odd number,
            all with supports of equal size: von Stengel, "Computing equilibria for
            two-person games", Handbook of Game Theory 3, 2002, section 3).
    """
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    _check_size(game, method, limit)
    scaled, _ = _scaled(game)
    solver = {
        "support_enumeration": _support_enumeration,
        "vertex_enumeration": _vertex_enumeration,
        "lemke_howson": _lemke_howson,
    }[method]
    out: list[Equilibrium] = []
    refused: EquilibriumError | None = None  # Lemke-Howson's first refused answer
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # nashpy's and the pivots' own
        for row, col in solver(*scaled):
            if method != "lemke_howson":
                out.append(verify_equilibrium(game, row, col, method=method))
                continue
            try:
                out.append(verify_equilibrium(game, row, col, method=method))
                break
            except EquilibriumError as err:
                refused = refused or err
    if not out and refused is not None:
        raise refused
    if not out:
        raise EquilibriumError(
            f"{method} found no equilibrium of this {game.shape[0]} x {game.shape[1]} game, "
            "which has at least one: the game is degenerate; use "
            + ("lp" if game.is_zero_sum else "another method")
            + " instead"
        )
    unequal = any(
        (e.row > _SUPPORT_TOLERANCE).sum() != (e.col > _SUPPORT_TOLERANCE).sum() for e in out
    )
    if unequal or (method != "lemke_howson" and len(out) % 2 == 0):
        warnings.warn(
            f"the game looks degenerate ({len(out)} equilibria found"
            + (", some with supports of unequal size" if unequal else "")
            + "): equilibria may be missing or repeated",
            DegenerateGameWarning,
            stacklevel=2,
        )
    return out
