"""The meta-game (SPEC section 3): a matrix game between driver policies and nature's strategies.

``G[i, j]`` is the driver's expected reward per step when policy ``i`` drives
against nature's strategy ``j``, on a road or a region; the driver maximises,
nature minimises. :func:`estimate` plays every pair at once on the batched
engine, with standard errors over the games; a game can also be given
directly, as a payoff file.

A :class:`MatrixGame` holds both players' payoffs, ``payoffs[0]`` (the row
player's, the driver's) and ``payoffs[1]`` (the column player's), each of
shape ``(m, n)``: the row player's payoff vector against a column mix ``y`` is
``payoffs[0] @ y``, the column player's against a row mix ``x`` is
``payoffs[1].T @ x``. The game is zero-sum when ``payoffs[1] == -payoffs[0]``.

**Payoff files** (CSV) hold the row player's matrix ``A`` of a zero-sum game:
one line per row (driver) strategy of comma-separated numbers. A first line of
column names and a first column of row names are optional and detected (a
first line or column that is not all numbers). Blank lines are ignored. A
ragged, non-numeric, NaN or infinite entry is refused with its line and
column. ``.npy`` files hold ``A``; ``.npz`` files hold ``A`` and, for a
general-sum game, ``B``.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from nature_game.episodes import Episodes
from nature_game.errors import NatureGameError, ParameterError
from nature_game.policy import DRIVER, NATURE, Policy
from nature_game.rules import Rules
from nature_game.seeding import as_seed_sequence, child
from nature_game.stacked import Assigned

__all__ = [
    "ROUNDS_PER_BATCH",
    "MatrixGame",
    "PayoffFileError",
    "check_payoff_file",
    "estimate",
    "read_payoffs",
    "sample_rounds",
]


class PayoffFileError(NatureGameError, ValueError):
    """A payoff file that cannot be read, naming the file, the line and the problem."""


def _names(given: Sequence[str] | None, count: int, prefix: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}{k}" for k in range(count))
    names = tuple(str(name) for name in given)
    if len(names) != count:
        raise ParameterError(f"need {count} {prefix} names, got {len(names)}")
    return names


@dataclass(frozen=True, eq=False)
class MatrixGame:
    """A two-player matrix game (see the module docstring).

    Attributes:
        payoffs: float ``(2, m, n)``, the row player's and the column player's payoffs.
        row_names: the row (driver) strategies' names.
        col_names: the column (nature) strategies' names.
        standard_errors: the row payoffs' standard errors ``(m, n)``, when estimated.
    """

    payoffs: np.ndarray
    row_names: tuple[str, ...]
    col_names: tuple[str, ...]
    standard_errors: np.ndarray | None = None

    def __post_init__(self) -> None:
        payoffs = np.array(self.payoffs, dtype=np.float64)
        if payoffs.ndim != 3 or payoffs.shape[0] != 2 or 0 in payoffs.shape:
            raise ParameterError(f"payoffs must have shape (2, m, n), not {payoffs.shape}")
        if not np.all(np.isfinite(payoffs)):
            raise ParameterError("payoffs must be finite")
        payoffs.flags.writeable = False
        object.__setattr__(self, "payoffs", payoffs)
        m, n = payoffs.shape[1:]
        object.__setattr__(self, "row_names", _names(self.row_names, m, "row_"))
        object.__setattr__(self, "col_names", _names(self.col_names, n, "col_"))
        if self.standard_errors is not None:
            se = np.array(self.standard_errors, dtype=np.float64)
            if se.shape != (m, n):
                raise ParameterError(f"standard errors must have shape {(m, n)}, not {se.shape}")
            object.__setattr__(self, "standard_errors", se)

    @classmethod
    def zero_sum(
        cls,
        matrix: np.ndarray | Sequence[Sequence[float]],
        row_names: Sequence[str] | None = None,
        col_names: Sequence[str] | None = None,
        standard_errors: np.ndarray | None = None,
    ) -> MatrixGame:
        """The zero-sum game where the row player gets ``matrix`` and the column player minus it."""
        a = np.asarray(matrix, dtype=np.float64)
        if a.ndim != 2:
            raise ParameterError(f"a payoff matrix must be 2-D, not shape {a.shape}")
        return cls(np.stack([a, -a]), row_names, col_names, standard_errors)

    @property
    def shape(self) -> tuple[int, int]:
        """``(m, n)``: the row player's and the column player's numbers of strategies."""
        return self.payoffs.shape[1], self.payoffs.shape[2]

    @property
    def row_payoffs(self) -> np.ndarray:
        """The row player's payoffs ``A``, ``(m, n)``."""
        return self.payoffs[0]

    @property
    def col_payoffs(self) -> np.ndarray:
        """The column player's payoffs ``B``, ``(m, n)``."""
        return self.payoffs[1]

    @property
    def is_zero_sum(self) -> bool:
        """Whether ``B = -A`` (to rounding)."""
        return bool(np.allclose(self.payoffs[1], -self.payoffs[0], rtol=0, atol=1e-12))

    def values(self, row: np.ndarray, col: np.ndarray) -> tuple[float, float]:
        """Both players' expected payoffs when they play mixed strategies ``row`` and ``col``."""
        return float(row @ self.payoffs[0] @ col), float(row @ self.payoffs[1] @ col)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MatrixGame):
            return NotImplemented
        return (
            np.array_equal(self.payoffs, other.payoffs)
            and self.row_names == other.row_names
            and self.col_names == other.col_names
        )

    def __hash__(self) -> int:
        return hash((self.payoffs.tobytes(), self.payoffs.shape, self.row_names, self.col_names))

    def frame(self, which: str = "payoffs") -> pd.DataFrame:
        """The row player's payoffs (or their ``"standard_errors"``) as a labelled frame."""
        values = self.payoffs[0] if which == "payoffs" else self.standard_errors
        if values is None:
            raise ParameterError("this game has no standard errors")
        return pd.DataFrame(values, index=list(self.row_names), columns=list(self.col_names))

    def write(self, path: str | PathLike[str]) -> list[Path]:
        """Write the row payoffs as a payoff file, with names; and the standard errors beside it.

        Returns:
            The files written: ``path``, and ``path`` with ``.se.csv`` when there are
            standard errors.
        """
        if not self.is_zero_sum:
            raise ParameterError("a CSV payoff file holds a zero-sum game; write .npz for others")
        path = Path(path)
        written = [path]
        self.frame().to_csv(path, index_label="driver")
        if self.standard_errors is not None:
            se_path = path.with_name(path.stem + ".se.csv")
            self.frame("standard_errors").to_csv(se_path, index_label="driver")
            written.append(se_path)
        return written


def _number(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def check_payoff_file(path: str | PathLike[str]) -> Path:
    """``path`` as a ``Path`` if it is a payoff file that can be read; the one wording if not.

    Every command that reads a payoff file (``equilibrium``, ``tournament``,
    ``selfplay``) refuses a missing one, a directory, a device and an unreadable
    file in these words, naming the file.

    Raises:
        PayoffFileError: what is wrong with ``path``.
    """
    path = Path(path)
    if path.is_dir():
        problem = "a directory, not a payoff file"
    elif not path.exists():
        problem = "no such payoff file"
    elif not path.is_file():
        problem = "not a regular file (a device or a pipe), not a payoff file"
    elif not os.access(path, os.R_OK):
        problem = "cannot read the payoff file (permission denied)"
    else:
        return path
    raise PayoffFileError(f"{path}: {problem}")


def read_payoffs(path: str | PathLike[str]) -> MatrixGame:
    """Read a payoff file: CSV (the module docstring's format), ``.npy`` or ``.npz``.

    Raises:
        PayoffFileError: naming the file, and the line and column of the problem.
    """
    path = check_payoff_file(path)
    if path.suffix in (".npy", ".npz"):
        return _read_numpy(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise PayoffFileError(f"{path}: not UTF-8 text ({err.reason})") from None
    return parse_payoffs(text, source=str(path))


def parse_payoffs(text: str, *, source: str = "payoffs") -> MatrixGame:
    """Parse the CSV payoff format (see the module docstring)."""
    rows = [
        (number, [cell.strip() for cell in cells])
        for number, cells in enumerate(csv.reader(io.StringIO(text)), start=1)
        if any(cell.strip() for cell in cells)
    ]
    if not rows:
        raise PayoffFileError(f"{source}: no payoffs (the file is empty)")
    header = None
    first_cells = rows[0][1]
    if any(_number(cell) is None for cell in first_cells[1:]) or (
        len(first_cells) == 1 and _number(first_cells[0]) is None
    ):
        header = first_cells
        rows = rows[1:]
    if not rows:
        raise PayoffFileError(f"{source}: a line of names but no payoffs")
    has_row_names = any(_number(cells[0]) is None for _, cells in rows)
    width = len(rows[0][1])
    values, row_names = [], []
    for number, cells in rows:
        if len(cells) != width:
            raise PayoffFileError(
                f"{source}, line {number}: {len(cells)} entries, but line {rows[0][0]} has "
                f"{width}; every line needs the same number"
            )
        if has_row_names:
            row_names.append(cells[0])
            cells = cells[1:]
        line = []
        for column, cell in enumerate(cells, start=2 if has_row_names else 1):
            value = _number(cell)
            if value is None:
                raise PayoffFileError(
                    f"{source}, line {number}, column {column}: {cell!r} is not a number"
                )
            if not math.isfinite(value):
                raise PayoffFileError(
                    f"{source}, line {number}, column {column}: {cell!r} is not a finite number"
                )
            line.append(value)
        values.append(line)
    n = len(values[0])
    if n == 0:
        raise PayoffFileError(f"{source}: the lines hold names but no payoffs")
    col_names = None
    if header is not None:
        col_names = header[1:] if has_row_names or len(header) == n + 1 else header
        if len(col_names) != n:
            raise PayoffFileError(
                f"{source}, line 1: {len(col_names)} column names for {n} columns of payoffs"
            )
    return MatrixGame.zero_sum(np.array(values), row_names or None, col_names)


def _read_numpy(path: Path) -> MatrixGame:
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise PayoffFileError(f"{path}: not a numpy file ({err})") from None
    if isinstance(data, np.ndarray):
        a, b = data, None
    else:
        with data:
            if "A" not in data.files:
                raise PayoffFileError(f"{path}: an .npz payoff file needs an array 'A' (and 'B')")
            a = data["A"]
            b = data["B"] if "B" in data.files else None
    if a.ndim != 2 or (b is not None and b.shape != a.shape):
        raise PayoffFileError(f"{path}: A must be 2-D and B the same shape; got {a.shape}")
    if not np.all(np.isfinite(a)) or (b is not None and not np.all(np.isfinite(b))):
        raise PayoffFileError(f"{path}: the payoffs hold NaN or infinity")
    if b is None:
        return MatrixGame.zero_sum(a)
    return MatrixGame(np.stack([a, b]), None, None)


def _check_sides(drivers: Mapping[str, Policy], natures: Mapping[str, Policy]) -> None:
    if not drivers or not natures:
        raise ParameterError("the meta-game needs at least one driver and one nature strategy")
    for name, policy in drivers.items():
        if policy.agent != DRIVER:
            raise ParameterError(f"{name!r} is not a driver policy")
    for name, policy in natures.items():
        if policy.agent != NATURE:
            raise ParameterError(f"{name!r} is not a nature policy")


def _play_pairs(
    drivers: Sequence[Policy],
    natures: Sequence[Policy],
    rules: Rules,
    *,
    games: int,
    steps: int,
    seed: int | np.random.SeedSequence,
) -> np.ndarray:
    """Mean per-step reward of ``games`` games of every pair, at once: ``(m, n, games)``."""
    m, n = len(drivers), len(natures)
    block = np.arange(m * n * games) // games  # i * n + j
    driver = Assigned(list(drivers), block // n)
    nature = Assigned(list(natures), block % n)
    episodes = Episodes(rules, nature, driver, games=m * n * games, seed=seed)
    reward = np.zeros(m * n * games)
    for _, _, step in episodes.play(steps):
        reward += step.reward
    return (reward / steps).reshape(m, n, games)


def estimate(
    drivers: Mapping[str, Policy],
    natures: Mapping[str, Policy],
    rules: Rules,
    *,
    games: int = 256,
    steps: int = 200,
    seed: int | np.random.SeedSequence = 0,
) -> MatrixGame:
    """Estimate the meta-game on ``rules.road``: every driver against every nature strategy.

    ``G[i, j]`` is the mean per-step reward of driver ``i`` against nature
    ``j`` over ``games`` games of ``steps`` steps, its standard error from the
    spread over games; all ``m * n * games`` games are played at once.

    Returns:
        The zero-sum :class:`MatrixGame` (the driver maximises ``G``) with standard errors.
    """
    _check_sides(drivers, natures)
    per_game = _play_pairs(
        list(drivers.values()), list(natures.values()), rules, games=games, steps=steps, seed=seed
    )
    se = per_game.std(axis=2, ddof=1) / math.sqrt(games) if games > 1 else None
    return MatrixGame.zero_sum(per_game.mean(axis=2), list(drivers), list(natures), se)


#: Rounds whose episodes :func:`sample_rounds` plays in one batch (part of what a seed means).
ROUNDS_PER_BATCH = 64


def sample_rounds(
    drivers: Mapping[str, Policy],
    natures: Mapping[str, Policy],
    rules: Rules,
    *,
    rounds: int,
    steps: int = 200,
    seed: int | np.random.SeedSequence = 0,
) -> np.ndarray:
    """The meta-game played afresh in the environment every round: ``(rounds, m, n)``.

    Entry ``[t, i, j]`` is the mean per-step reward of one episode of ``steps``
    steps of driver ``i`` against nature's strategy ``j``, a new episode for
    every round and pair; its expectation is :func:`estimate`'s ``G[i, j]``.
    The episodes of :data:`ROUNDS_PER_BATCH` rounds are played at once, those of
    batch ``b`` seeded from child ``b`` of ``seed`` (:func:`nature_game.seeding.child`);
    a last, partial batch is played whole and cut, so round ``t``'s payoffs depend
    only on the seed and ``t``, not on how many rounds are asked for.
    """
    _check_sides(drivers, natures)
    if rounds < 1 or steps < 1:
        raise ParameterError(f"rounds and steps must be positive, not {rounds} and {steps}")
    root = as_seed_sequence(seed)
    batches = [
        _play_pairs(
            list(drivers.values()),
            list(natures.values()),
            rules,
            games=ROUNDS_PER_BATCH,
            steps=steps,
            seed=child(root, batch),
        )
        for batch in range(-(-rounds // ROUNDS_PER_BATCH))
    ]
    return np.moveaxis(np.concatenate(batches, axis=2), 2, 0)[:rounds]
