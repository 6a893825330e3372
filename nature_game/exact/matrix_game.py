r"""Zero-sum matrix games, solved exactly and certified: the state games of Shapley's sweeps.

Each state's game of :mod:`nature_game.exact.minimax` (the driver's 3 actions against
nature's lane sets, or a basis's drivers against nature's strategies) is a matrix game
``M`` whose row player maximises. It is solved by the simplex method (Dantzig; the
textbook reduction of a matrix game to a linear programme, e.g. Thie & Keough 2008,
section 9.3): with ``M' = (M - min M) / (max M - min M) + 1``, in ``[1, 2]`` (scaled so
that a game whose payoffs differ by ``1e-4`` is as well conditioned as one whose payoffs
differ by 1), the column player's LP ``max 1.w`` s.t. ``M' w <= 1``, ``w >= 0`` has one
constraint per row, so its tableau is ``R + 1`` rows by ``K + R + 1`` columns. Bland's
rule keeps it from cycling, and Harris's two-pass ratio test keeps it off pivots of
rounding size. Its optimum is ``1 / val(M')``; the column player's strategy is
``w / 1.w`` and the row player's the dual prices of the constraints, normalised. The
simplex is compiled (numba) and called inside the compiled sweeps: a state's game costs a
few pivots of that small tableau.

**Where rounding defeats the simplex.** In games of nearly alike strategies (basis
drivers whose payoffs differ by ``1e-9``, met in the growth on roads ``c``, ``f`` and
``j``) the tableau can lose its pivot row, or every dual of the final tableau can round to
zero. The compiled simplex then says so (a NaN value, never a guess) and the game is
solved again by HiGHS's dual simplex (scipy's :func:`~scipy.optimize.linprog`, tight
tolerances) on the same scaled game, in :func:`lp_game`. Its answer is used only once
certified: the row strategy guarantees at least, and the column strategy concedes at
most, values within :data:`CERTIFIED` of each other (in units of the game's range), the
value being their midpoint. A game neither solver can certify raises
:class:`ArithmeticError`; the sweeps turn it into a
:class:`~nature_game.base.errors.SolverError`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from nature_game.base.errors import ParameterError, SolverError

__all__ = ["CERTIFIED", "lp_game", "matrix_game_value"]

#: The smallest tableau entry the simplex pivots on. The scaled payoffs are in [1, 2], so
#: an entry below this is rounding of an exact zero: pivoting on one (3.9e-12, met in a
#: restricted game of near-duplicate strategies) blows the tableau up to 1e16.
_PIVOT = 1e-9
#: Harris's tolerance of the ratio test (its first pass), on right-hand sides of order 1.
_HARRIS = 1e-9
#: A reduced cost counts as negative (the entering column) below minus this.
_REDUCED = 1e-12
#: How far below the value (a share of the game's range, at least 1) a pure strategy may
#: guarantee where rounding lost the mixed one (:func:`_pure_strategy`).
_LOST = 1e-7
#: The widest gap, in units of the game's range, between what :func:`lp_game`'s two
#: strategies guarantee: its certificate of optimality.
CERTIFIED = 1e-9


@njit(cache=True, nogil=True)
def _solve_game(
    payoff: np.ndarray,
    rows: int,
    columns: int,
    tableau: np.ndarray,
    basis: np.ndarray,
    x: np.ndarray,
) -> float:
    """The value of the matrix game ``payoff[:rows, :columns]`` (the row player maximises).

    The simplex method on the column player's LP (see the module docstring) in
    ``tableau`` ``(rows + 1, >= columns + rows + 1)`` with Bland's rule; ``x`` gets the
    row player's optimal strategy and ``tableau[:rows, -1]`` with ``basis`` the column
    player's (read by :func:`_column_strategy`). NaN where rounding defeated it.
    """
    low = high = payoff[0, 0]
    for a in range(rows):
        for k in range(columns):
            low = min(low, payoff[a, k])
            high = max(high, payoff[a, k])
    # M' = (M - low) / scale + 1 in [1, 2]: positive, and as well conditioned as the game
    scale = high - low if high > low else 1.0
    width = columns + rows + 1
    last = width - 1
    for i in range(rows + 1):
        for j in range(width):
            tableau[i, j] = 0.0
    for a in range(rows):
        for k in range(columns):
            tableau[a, k] = (payoff[a, k] - low) / scale + 1.0
        tableau[a, columns + a] = 1.0
        tableau[a, last] = 1.0
        basis[a] = columns + a
    for k in range(columns):
        tableau[rows, k] = -1.0
    while True:
        enter = -1
        for j in range(last):
            if tableau[rows, j] < -_REDUCED:
                enter = j
                break
        if enter < 0:
            break
        # Harris's two-pass ratio test: the rows whose ratio is within the tolerance of
        # the least, then of those the largest pivot (the least ratio alone may sit on
        # a pivot of rounding size, which blows the tableau up)
        bound = np.inf
        for i in range(rows):
            if tableau[i, enter] > _PIVOT:
                bound = min(bound, (max(tableau[i, last], 0.0) + _HARRIS) / tableau[i, enter])
        leave = -1
        largest = 0.0
        for i in range(rows):
            entry = tableau[i, enter]
            if entry > _PIVOT and max(tableau[i, last], 0.0) / entry <= bound and entry > largest:
                leave, largest = i, entry
        if leave < 0:  # a bounded LP always has one: rounding lost it, say so, never guess
            return np.nan
        pivot = tableau[leave, enter]
        for j in range(width):
            tableau[leave, j] /= pivot
        for i in range(rows + 1):
            if i != leave:
                factor = tableau[i, enter]
                if factor != 0.0:
                    for j in range(width):
                        tableau[i, j] -= factor * tableau[leave, j]
        basis[leave] = enter
    total = tableau[rows, last]
    value = (1.0 / total - 1.0) * scale + low
    mass = 0.0
    for a in range(rows):
        x[a] = max(tableau[rows, columns + a], 0.0)
        mass += x[a]
    if mass > 0.0:
        for a in range(rows):
            x[a] /= mass
    elif not _pure_strategy(payoff, rows, columns, value, True, x):
        return np.nan  # rounding left no dual mass, and no pure row guarantees the value
    return value


@njit(cache=True, nogil=True)
def _entry(payoff: np.ndarray, line: int, other: int, by_rows: bool) -> float:
    """``payoff[line, other]`` (``by_rows``) or ``payoff[other, line]``."""
    return payoff[line, other] if by_rows else payoff[other, line]


@njit(cache=True, nogil=True)
def _pure_strategy(
    payoff: np.ndarray, rows: int, columns: int, value: float, by_rows: bool, strategy: np.ndarray
) -> bool:
    """A pure optimal strategy where the simplex's rounding lost the mixed one.

    In a game whose rows (or columns) differ by about 1e-9, as nearly alike basis drivers
    make them, every dual of the final tableau can round to zero or below, leaving no
    strategy to read. The row of the best guarantee (``max_a min_k payoff[a, k]``; for the
    column player, ``min_k max_a``) is then taken, and only if it guarantees ``value``
    within :data:`_LOST` of the game's range: an optimal strategy up to that, never a
    guess. Returns whether one was found.
    """
    low = high = payoff[0, 0]
    for a in range(rows):
        for k in range(columns):
            low = min(low, payoff[a, k])
            high = max(high, payoff[a, k])
    lines, length = (rows, columns) if by_rows else (columns, rows)
    best, guarantee = 0, 0.0
    for i in range(lines):
        worst = _entry(payoff, i, 0, by_rows)
        for k in range(1, length):
            entry = _entry(payoff, i, k, by_rows)
            worst = min(worst, entry) if by_rows else max(worst, entry)
        if i == 0 or (worst > guarantee if by_rows else worst < guarantee):
            best, guarantee = i, worst
    shortfall = value - guarantee if by_rows else guarantee - value
    if shortfall > _LOST * max(high - low, 1.0):
        return False
    for i in range(lines):
        strategy[i] = 0.0
    strategy[best] = 1.0
    return True


@njit(cache=True, nogil=True)
def _column_strategy(
    tableau: np.ndarray,
    basis: np.ndarray,
    payoff: np.ndarray,
    rows: int,
    columns: int,
    value: float,
    y: np.ndarray,
) -> bool:
    """The column player's optimal strategy ``y`` from :func:`_solve_game`'s final tableau.

    ``payoff`` and ``value`` are the game and its value, for :func:`_pure_strategy` where
    rounding left no mass on the basis's columns. Returns whether one was found.
    """
    last = columns + rows
    for k in range(columns):
        y[k] = 0.0
    mass = 0.0
    for i in range(rows):
        if basis[i] < columns:
            y[basis[i]] = max(tableau[i, last], 0.0)
            mass += y[basis[i]]
    if mass > 0.0:
        for k in range(columns):
            y[k] /= mass
        return True
    return _pure_strategy(payoff, rows, columns, value, False, y)


@njit(cache=True, nogil=True)
def _solve_state(
    payoff: np.ndarray,
    rows: int,
    columns: int,
    tableau: np.ndarray,
    basis: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    strategies: bool,
) -> float:
    """:func:`_solve_game`, and with ``strategies`` :func:`_column_strategy` into ``y``.

    NaN where the simplex failed at either (the caller solves the game otherwise).
    """
    value = _solve_game(payoff, rows, columns, tableau, basis, x)
    if np.isnan(value) or not strategies:
        return value
    return value if _column_strategy(tableau, basis, payoff, rows, columns, value, y) else np.nan


@njit(cache=True, nogil=True)
def _unique_lines(
    payoff: np.ndarray, rows: int, columns: int, kept: np.ndarray, by_rows: bool
) -> int:
    """Move the rows (or columns) of ``payoff[:rows, :columns]`` unlike every earlier one first.

    Lines equal within ``1e-12`` (two basis drivers, or two nature strategies, that act
    alike in a state) are one strategy to the game, and left in they make the simplex's
    tableau degenerate beyond what floating point resolves. ``kept[t]`` gets the original
    index of line ``t``; returns how many are kept. The value is unchanged; a line left
    out gets weight 0.
    """
    lines, length = (rows, columns) if by_rows else (columns, rows)
    count = 0
    for i in range(lines):
        duplicate = False
        for t in range(count):
            same = True
            for k in range(length):
                if abs(_entry(payoff, i, k, by_rows) - _entry(payoff, t, k, by_rows)) > 1e-12:
                    same = False
                    break
            if same:
                duplicate = True
                break
        if not duplicate:
            if count != i:
                for k in range(length):
                    if by_rows:
                        payoff[count, k] = payoff[i, k]
                    else:
                        payoff[k, count] = payoff[k, i]
            kept[count] = i
            count += 1
    return count


def _distribution(weights: np.ndarray) -> np.ndarray | None:
    """``weights`` clipped at 0 and normalised, or ``None`` where nothing is left."""
    weights = np.clip(weights, 0.0, None)
    mass = weights.sum()
    return weights / mass if mass > 0 else None


def lp_game(payoff: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """A matrix game solved by HiGHS's dual simplex and certified (the row player maximises).

    The row player's LP ``max v`` s.t. ``x . M'[:, k] >= v`` for every column, ``x`` a
    distribution, on the scaled game ``M'`` of the module docstring; the column player's
    strategy is the LP's dual prices of those constraints. Both strategies are clipped at
    0 and normalised, then certified: ``max_a (M' y)[a] - min_k (x M')[k]``, the gap
    between what they guarantee (it bounds each one's distance from optimal), must be at
    most :data:`CERTIFIED`. The value is the midpoint, unscaled.

    Raises:
        ArithmeticError: where HiGHS finds no optimum or its strategies are not certified.
    """
    from scipy.optimize import linprog  # lazy: only a game the simplex lost needs it

    rows, columns = payoff.shape
    low, high = float(payoff.min()), float(payoff.max())
    scale = high - low if high > low else 1.0
    scaled = (payoff - low) / scale + 1.0
    result = linprog(
        np.r_[np.zeros(rows), -1.0],
        A_ub=np.c_[-scaled.T, np.ones(columns)],
        b_ub=np.zeros(columns),
        A_eq=np.r_[np.ones(rows), 0.0][None, :],
        b_eq=[1.0],
        bounds=[(0.0, None)] * rows + [(None, None)],
        method="highs-ds",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    if result.status != 0:
        raise ArithmeticError(f"HiGHS found no optimum of the matrix game ({result.message})")
    x = _distribution(result.x[:rows])
    y = _distribution(-result.ineqlin.marginals)
    if x is None or y is None:
        raise ArithmeticError("HiGHS's strategies of the matrix game have no mass")
    guaranteed, conceded = float((x @ scaled).min()), float((scaled @ y).max())
    if conceded - guaranteed > CERTIFIED:
        raise ArithmeticError(
            "HiGHS's strategies of the matrix game are not certified: they guarantee "
            f"values {conceded - guaranteed:.1e} of its range apart"
        )
    return ((guaranteed + conceded) / 2 - 1.0) * scale + low, x, y


def matrix_game_value(payoff: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """The value and optimal strategies of a zero-sum matrix game (the row player maximises).

    The compiled simplex of the module docstring, as Shapley's sweeps solve each
    state's game (3 rows in :func:`~nature_game.exact.minimax.minimax`, a basis's size
    in :func:`~nature_game.exact.minimax.restricted_game`), and HiGHS's certified
    solve (:func:`lp_game`) where rounding defeats it.

    Args:
        payoff: float ``(R, K)``, the row player's payoff.

    Returns:
        The value, the row player's strategy ``(R,)`` and the column player's ``(K,)``.

    Raises:
        ParameterError: where ``payoff`` is not a 2-d table of finite numbers.
        SolverError: where neither solver gives a certified answer.
    """
    payoff = np.ascontiguousarray(payoff, dtype=np.float64)
    if payoff.ndim != 2 or min(payoff.shape) < 1 or not np.all(np.isfinite(payoff)):
        raise ParameterError(
            f"a matrix game is a 2-d table of finite payoffs, not shape {payoff.shape}"
        )
    rows, columns = payoff.shape
    tableau = np.empty((rows + 1, columns + rows + 1))
    basis = np.empty(rows, dtype=np.int64)
    x, y = np.empty(rows), np.empty(columns)
    value = _solve_state(payoff, rows, columns, tableau, basis, x, y, True)
    if not np.isnan(value):
        return float(value), x, y
    try:
        return lp_game(payoff)
    except ArithmeticError as err:
        raise SolverError(f"a {rows} x {columns} matrix game defeated both solvers: {err}") from err
