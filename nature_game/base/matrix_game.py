"""Matrix games and payoff files (``docs/tournaments.md``, "Payoff files").

A :class:`MatrixGame` holds both players' payoffs, ``payoffs[0]`` (the row
player's; in a meta-game, the driver's) and ``payoffs[1]`` (the column player's), each of
shape ``(m, n)``: the row player's payoff vector against a column mix ``y`` is
``payoffs[0] @ y``, the column player's against a row mix ``x`` is
``payoffs[1].T @ x``. The game is zero-sum when ``payoffs[1] == -payoffs[0]``. The
meta-game of a road (``docs/game.md``) is one, estimated by
:func:`nature_game.policies.metagame.estimate`.

**Payoff files** give a game directly: a CSV file of the row player's payoffs ``A`` of a
zero-sum game, a bare matrix or a table with names; an ``.npy`` file of ``A``; or an ``.npz``
file of ``A`` and, for a general-sum game, ``B``, with the strategies' names if given.
:func:`read_payoffs` reads them exactly or refuses them in one line naming the file, the line
and the column; :meth:`MatrixGame.write` writes a game so that it reads back the same.
Payoffs larger in size than :data:`MAX_PAYOFF` are refused.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from nature_game.base.errors import NatureGameError, ParameterError
from nature_game.base.inputs import (
    NotUTF8Error,
    decode_text,
    load_arrays,
    numpy_kind,
    real_array,
    without_bom,
)

__all__ = [
    "MAX_PAYOFF",
    "MatrixGame",
    "PayoffFileError",
    "check_payoff_file",
    "parse_payoffs",
    "read_payoffs",
]


#: The largest payoff, in absolute value, that a game may hold. Far above any game of the
#: project (a meta-game's payoffs are rewards per step, in [-2, 0]) and far enough below
#: float64's largest number (1.8e308) that every sum a learner or a report forms stays
#: finite: a total over 10**12 rounds of differences of payoffs, 2e112, and its square (the
#: variances of the leaderboard's intervals), 4e224. Values near 1e308 overflow in the first
#: sum of two of them.
MAX_PAYOFF = 1e100
#: The first cells of a payoff file's first line that make its first column the row names.
_CORNERS = ("", "driver")
_NUMERAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_SPACES = " \t"
_NPZ_ARRAYS = ("A", "B", "row_names", "col_names")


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
        if np.abs(payoffs).max() > MAX_PAYOFF:
            raise ParameterError(f"payoffs must be at most {MAX_PAYOFF:g} in size")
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
        """Write the game as a payoff file that :func:`read_payoffs` reads back the same.

        A path ending in ``.npz`` gets any game: ``A``, ``B`` (unless it is exactly ``-A``),
        ``row_names`` and ``col_names``. Any other path gets a zero-sum game as CSV, a table
        with names whose first cell is ``driver``. The standard errors, when there are some,
        go beside it, in the same CSV form: ``path`` with ``.se.csv`` for its extension.

        Returns:
            The files written: ``path``, then the standard errors' file if any.

        Raises:
            ParameterError: for a general-sum game in CSV, names that a CSV file cannot
                hold (empty, with spaces around them, or twice on one side), or names with
                a NUL character in ``.npz``.
        """
        path = Path(path)
        se_path = path.with_name(path.stem + ".se.csv")
        if path.suffix.lower() == ".npy":
            raise ParameterError(f"{path}: an .npy file holds no names; write .csv or .npz")
        if path.suffix.lower() == ".npz":
            arrays = {"A": self.payoffs[0], "B": self.payoffs[1]}
            if np.array_equal(self.payoffs[1], -self.payoffs[0]):
                del arrays["B"]
            if any("\0" in name for name in (*self.row_names, *self.col_names)):
                raise ParameterError(f"{path}: numpy drops a name's NUL characters; remove them")
            arrays["row_names"] = np.array(self.row_names, dtype=str)
            arrays["col_names"] = np.array(self.col_names, dtype=str)
            if self.standard_errors is not None:
                _check_csv_names(self.row_names, self.col_names)
            with open(path, "wb") as handle:
                np.savez(handle, **arrays)
        else:
            if not np.array_equal(self.payoffs[1], -self.payoffs[0]):
                raise ParameterError(
                    f"{path}: a CSV payoff file holds a zero-sum game; write .npz for this one"
                )
            _check_csv_names(self.row_names, self.col_names)
            _write_table(path, self.payoffs[0], self.row_names, self.col_names)
        if self.standard_errors is None:
            return [path]
        _write_table(se_path, self.standard_errors, self.row_names, self.col_names)
        return [path, se_path]


def _check_csv_names(row_names: Sequence[str], col_names: Sequence[str]) -> None:
    for side, names in (("row", row_names), ("column", col_names)):
        for name in names:
            if not name or name != name.strip(_SPACES):
                raise ParameterError(
                    f"the {side} name {name!r} cannot be written to a CSV payoff file: a name "
                    "there is not empty and has no spaces around it"
                )
        if len(set(names)) < len(names):
            twice = next(name for name in names if names.count(name) > 1)
            raise ParameterError(f"the {side} name {twice!r} is given twice")


def _csv_cell(cell: str | float) -> str:
    if not isinstance(cell, str):
        return repr(float(cell))  # the shortest text that reads back to the same float
    if any(char in cell for char in ',"\r\n'):
        return '"' + cell.replace('"', '""') + '"'
    return cell


def _write_table(
    path: Path, values: np.ndarray, row_names: Sequence[str], col_names: Sequence[str]
) -> None:
    """A table with names (the first CSV form of ``docs/tournaments.md``), corner ``driver``."""
    lines = [["driver", *col_names]]
    lines += [[name, *row] for name, row in zip(row_names, values.tolist(), strict=True)]
    text = "".join(",".join(_csv_cell(cell) for cell in line) + "\n" for line in lines)
    path.write_text(text, encoding="utf-8", newline="")


def _payoff_problem(value: float, cell: str | None = None) -> str | None:
    """What is wrong with a payoff (written ``cell`` in the file), or ``None``."""
    shown = repr(cell) if cell is not None else repr(value)
    if not math.isfinite(value) and (cell is None or _NOT_FINITE.fullmatch(cell)):
        return f"{shown} is not a finite number"
    if abs(value) > MAX_PAYOFF:
        return (
            f"{shown} is larger in size than {MAX_PAYOFF:g}, the largest payoff nature-game "
            'reads (docs/tournaments.md, "Payoff files")'
        )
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
    """Read a payoff file: CSV, ``.npy`` or ``.npz`` (``docs/tournaments.md``, "Payoff files").

    The extension says which (``.npy`` and ``.npz`` in any case; CSV otherwise), and the
    contents must agree: a numpy file named ``.csv`` is refused, as is a CSV file named
    ``.npy``.

    Raises:
        PayoffFileError: naming the file, and the line and column of the problem.
    """
    path = check_payoff_file(path)
    if path.suffix.lower() in (".npy", ".npz"):
        return _read_numpy(path)
    data = path.read_bytes()
    found = numpy_kind(data[:8])
    if found is not None:
        raise PayoffFileError(f"{path}: a numpy file, not CSV text; name it {found}")
    try:
        text = decode_text(data)
    except NotUTF8Error as err:
        raise PayoffFileError(
            f"{path}, line {err.line}, character {err.column}: not UTF-8 text ({err.reason})"
        ) from None
    return parse_payoffs(text, source=str(path))


def _records(text: str, source: str) -> list[tuple[int, list[str]]]:
    """The CSV records of ``text`` that are not blank: (the line each starts on, its cells)."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    records = []
    while True:
        line = reader.line_num + 1
        try:
            cells = next(reader)
        except StopIteration:
            return records
        except csv.Error as err:
            raise PayoffFileError(
                f"{source}, line {line}: {err}; a cell in quotes ends with a quote followed by "
                "a comma or the end of the line, and a quote inside it is doubled"
            ) from None
        cells = [cell.strip(_SPACES) for cell in cells]
        if cells not in ([], [""]):
            records.append((line, cells))


def _is_number(cell: str) -> bool:
    return bool(_NUMERAL.fullmatch(cell) or _NOT_FINITE.fullmatch(cell))


def _check_names(names: Sequence[str], where: Sequence[str], what: str, source: str) -> None:
    """Every name non-empty and unique; ``where[k]`` says where name ``k`` is in the file."""
    first: dict[str, int] = {}
    for k, name in enumerate(names):
        if not name:
            raise PayoffFileError(f"{source}, {where[k]}: an empty {what}; each strategy needs one")
        if name in first:
            raise PayoffFileError(
                f"{source}, {where[k]}: the {what} {name!r} is given twice (first at "
                f"{where[first[name]]})"
            )
        first[name] = k


def parse_payoffs(text: str, *, source: str = "payoffs") -> MatrixGame:
    """Parse a CSV payoff file's text (``docs/tournaments.md``, "Payoff files").

    The first line's first cell decides the form: a number, a bare matrix; empty or
    ``driver``, a table with column names and row names; anything else, a line of column
    names above a matrix.

    Raises:
        PayoffFileError: naming ``source``, the line and the column of the problem.
    """
    records = _records(without_bom(text), source)
    if not records:
        raise PayoffFileError(f"{source}: no payoffs (the file is empty)")
    first_line, first = records[0]
    width = len(first)
    for line, cells in records[1:]:
        if len(cells) != width:
            raise PayoffFileError(
                f"{source}, line {line}, column {min(len(cells), width) + 1}: {len(cells)} "
                f"{'cell' if len(cells) == 1 else 'cells'}, but line {first_line} has {width}; "
                "every line needs the same number"
            )
    header = None if _is_number(first[0]) else first
    labelled = header is not None and header[0] in _CORNERS
    rows = records if header is None else records[1:]
    if not rows:
        raise PayoffFileError(f"{source}: a line of names but no payoffs")
    skip = 1 if labelled else 0
    if width == skip:
        raise PayoffFileError(f"{source}: the lines hold names but no payoffs")
    col_names = None if header is None else header[skip:]
    if col_names is not None:
        columns = [f"line {first_line}, column {k + skip + 1}" for k in range(len(col_names))]
        _check_names(col_names, columns, "column name", source)
    row_names = [cells[0] for _, cells in rows] if labelled else None
    if row_names is not None:
        _check_names(row_names, [f"line {line}, column 1" for line, _ in rows], "row name", source)
    hint = (
        " (a first column of row names needs the first line to begin with an empty cell or "
        "'driver')"
        if header is not None and not labelled
        else ""
    )
    values = []
    for line, cells in rows:
        row = []
        for column, cell in enumerate(cells[skip:], start=skip + 1):
            if not _is_number(cell):
                shown = "an empty cell" if not cell else f"{cell!r}"
                raise PayoffFileError(
                    f"{source}, line {line}, column {column}: {shown} is not a number"
                    + (hint if column == 1 else "")
                )
            value = float(cell)
            problem = _payoff_problem(value, cell)
            if problem is not None:
                raise PayoffFileError(f"{source}, line {line}, column {column}: {problem}")
            row.append(value)
        values.append(row)
    return MatrixGame.zero_sum(np.array(values), row_names, col_names)


def _names_array(
    arrays: Mapping[str, np.ndarray], key: str, count: int, path: Path
) -> tuple[str, ...] | None:
    if key not in arrays:
        return None
    names = arrays[key]
    where = f"{path}, array {key!r}"
    if names.dtype.kind != "U" or names.shape != (count,):
        raise PayoffFileError(
            f"{where}: {names.shape} {names.dtype}; it must hold {count} names (text, 1-D)"
        )
    listed = [str(name) for name in names]
    _check_names(listed, [f"name {k}" for k in range(count)], "name", where)
    return tuple(listed)


def _read_numpy(path: Path) -> MatrixGame:
    arrays = load_arrays(path, PayoffFileError, "a payoff file")
    if path.suffix.lower() == ".npy":
        arrays = {"A": arrays[""]}
        where = {"A": str(path)}
    else:
        unknown = sorted(set(arrays) - set(_NPZ_ARRAYS))
        if "A" not in arrays or unknown:
            raise PayoffFileError(
                f"{path}: holds the arrays {', '.join(map(repr, sorted(arrays))) or 'none'}; "
                "a payoff .npz holds 'A' and, for a general-sum game, 'B', and may hold "
                "'row_names' and 'col_names'"
            )
        where = {key: f"{path}, array {key!r}" for key in ("A", "B")}
    a = real_array(arrays["A"], where["A"], PayoffFileError)
    if a.ndim != 2 or a.size == 0:
        raise PayoffFileError(
            f"{where['A']}: has shape {a.shape}; the payoffs are a matrix, 2-D and not empty"
        )
    payoffs = [a]
    if "B" in arrays:
        b = real_array(arrays["B"], where["B"], PayoffFileError)
        if b.shape != a.shape:
            raise PayoffFileError(f"{where['B']}: has shape {b.shape}, not A's {a.shape}")
        payoffs.append(b)
    for key, values in zip(("A", "B"), payoffs, strict=False):
        bad = ~np.isfinite(values) | (np.abs(values) > MAX_PAYOFF)
        if bad.any():
            i, j = (int(k) for k in np.argwhere(bad)[0])
            problem = _payoff_problem(float(values[i, j]))
            raise PayoffFileError(f"{where[key]}, entry [{i}, {j}]: {problem}")
    m, n = a.shape
    row_names = _names_array(arrays, "row_names", m, path)
    col_names = _names_array(arrays, "col_names", n, path)
    if len(payoffs) == 1:
        return MatrixGame.zero_sum(a, row_names, col_names)
    return MatrixGame(np.stack(payoffs), row_names, col_names)
