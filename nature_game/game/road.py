r"""Roads: a grid of lanes by rows with a navigability per cell (docs/game.md, "Roads").

A road is ``W`` lanes (numbered ``0 .. W-1`` left to right) by ``L`` rows
(numbered ``0 .. L-1`` in the direction of travel), cut into regions of
``region_length`` rows. It is written the way Rosman & Ramamoorthy (ICRA 2010,
figure 2) draw their roads, the direction of travel up the page::

    .#.#.      <- row 4 (the first line is the farthest row)
    .#.#.
    .#.#.
    .#.#.
    .#.#.      <- row 0 (the last line)

``#`` is paved (navigability 1), ``.`` unpaved (0) and a digit ``d`` has
navigability ``d/9``. Blank lines and lines starting with ``;`` are ignored.
A file is UTF-8 text; a byte-order mark at its start and the line ends (LF, CRLF or CR)
are not part of the road (:mod:`nature_game.base.inputs`). A cell *is paved* when its
navigability is at least :data:`PAVED_THRESHOLD`.

Example:
    >>> road = Road.from_text(".#.#.\n" * 5)
    >>> road.lanes, road.length, road.n_regions
    (5, 5, 1)
    >>> Road.from_text(road.to_text()) == road
    True
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from os import PathLike
from pathlib import Path

import numpy as np

from nature_game.base import checks
from nature_game.base.errors import ParameterError, RoadFormatError
from nature_game.base.inputs import NotUTF8Error, decode_text, split_lines, without_bom

__all__ = ["PAVED_THRESHOLD", "Road", "cell_symbol"]

#: A cell is paved when its navigability is at least this (docs/game.md, "Roads").
PAVED_THRESHOLD = 0.5

_PAVED, _UNPAVED = "#", "."
_DIGIT_SCALE = 9
_SYMBOLS = "'#' (paved), '.' (unpaved) or a digit d (navigability d/9)"


class Road:
    """An immutable road: navigability per cell, cut into regions.

    Args:
        navigability: array-like of shape ``(length, lanes)``, row 0 first,
            values in ``[0, 1]``.
        region_length: rows per region; ``length`` must be a multiple of it.
        name: an optional label (a built-in road's name); it is not part of
            the road's identity, so two roads with the same cells are equal.

    Raises:
        ValueError: for an empty, non-finite or out-of-range grid, or a
            length that is not a multiple of ``region_length``.
    """

    __slots__ = ("_navigability", "_paved", "name", "region_length")

    def __init__(
        self,
        navigability: Sequence[Sequence[float]] | np.ndarray,
        region_length: int = 5,
        *,
        name: str | None = None,
    ) -> None:
        grid = np.array(navigability, dtype=np.float64)
        if grid.ndim != 2 or grid.size == 0:
            raise ParameterError(
                "a road's navigability must be a non-empty 2-D array of shape "
                f"(length, lanes); got shape {grid.shape}"
            )
        if not np.all(np.isfinite(grid)) or grid.min() < 0 or grid.max() > 1:
            raise ParameterError("a road's navigability must lie in [0, 1] in every cell")
        region_length = checks.integer("region_length", region_length, low=1)
        if grid.shape[0] % region_length:
            raise ParameterError(
                f"a road of {grid.shape[0]} rows cannot be cut into regions of "
                f"{region_length} rows (its length must be a multiple of "
                "region_length)"
            )
        grid.flags.writeable = False
        paved = grid >= PAVED_THRESHOLD
        paved.flags.writeable = False
        self._navigability = grid
        self._paved = paved
        self.region_length = int(region_length)
        self.name = name

    # -- the grid ------------------------------------------------------------

    @property
    def navigability(self) -> np.ndarray:
        """Navigability per cell, shape ``(length, lanes)``, row 0 first (read-only)."""
        return self._navigability

    @property
    def paved(self) -> np.ndarray:
        """Whether each cell is paved, shape ``(length, lanes)`` (read-only)."""
        return self._paved

    @property
    def lanes(self) -> int:
        """The number of lanes ``W``."""
        return self._navigability.shape[1]

    @property
    def length(self) -> int:
        """The number of rows ``L``."""
        return self._navigability.shape[0]

    # -- regions -------------------------------------------------------------

    @property
    def n_regions(self) -> int:
        """The number of regions, ``length // region_length``."""
        return self.length // self.region_length

    def region_of(self, row: int) -> int:
        """The region that holds ``row`` (rows 0-4 are region 0 by default)."""
        if not 0 <= row < self.length:
            raise IndexError(f"row {row} is off a road of {self.length} rows")
        return row // self.region_length

    def region(self, index: int) -> Road:
        """Region ``index`` as a road of its own (``region_length`` rows)."""
        if not 0 <= index < self.n_regions:
            raise IndexError(f"region {index} is off a road of {self.n_regions} regions")
        start = index * self.region_length
        return Road(
            self._navigability[start : start + self.region_length],
            self.region_length,
        )

    def regions(self) -> list[Road]:
        """Every region in order, region 0 first."""
        return [self.region(k) for k in range(self.n_regions)]

    @classmethod
    def concatenate(cls, roads: Iterable[Road], *, name: str | None = None) -> Road:
        """One road made of ``roads`` end to end, the first one at row 0.

        All roads must have the same lanes and region length.
        """
        parts = list(roads)
        if not parts:
            raise ParameterError("cannot concatenate an empty list of roads")
        first = parts[0]
        for part in parts[1:]:
            if (part.lanes, part.region_length) != (first.lanes, first.region_length):
                raise ParameterError(
                    "roads to concatenate must share lanes and region_length; got "
                    f"{first.lanes} lanes/{first.region_length} rows and "
                    f"{part.lanes} lanes/{part.region_length} rows"
                )
        return cls(
            np.concatenate([p.navigability for p in parts]),
            first.region_length,
            name=name,
        )

    # -- text format ---------------------------------------------------------

    @classmethod
    def from_text(
        cls,
        text: str,
        region_length: int = 5,
        *,
        source: str | None = None,
        name: str | None = None,
    ) -> Road:
        """Parse the text format of docs/game.md, "Roads".

        Args:
            text: the drawing, the last line being row 0.
            region_length: rows per region.
            source: the file the text came from, named in errors.
            name: a label for the road.

        Raises:
            RoadFormatError: for an unknown character, ragged lines, an empty
                road or a length that is not a multiple of ``region_length``,
                with the line and column of the problem.
        """
        rows: list[list[float]] = []
        line_numbers: list[int] = []
        for number, line in enumerate(split_lines(without_bom(text)), start=1):
            stripped = line.strip()
            if not stripped or stripped.startswith(";"):
                continue
            if rows and len(line) != len(rows[0]):
                raise RoadFormatError(
                    f"this line has {len(line)} lanes but line {line_numbers[0]} "
                    f"has {len(rows[0])}; every row needs the same number of lanes",
                    line=number,
                    column=min(len(line), len(rows[0])) + 1,
                    source=source,
                )
            rows.append(
                [
                    _cell_value(char, line=number, column=col, source=source)
                    for col, char in enumerate(line, start=1)
                ]
            )
            line_numbers.append(number)
        if not rows:
            raise RoadFormatError(
                "the road has no rows (every line is blank or a ';' comment)",
                line=1,
                column=1,
                source=source,
            )
        region_length = checks.integer("region_length", region_length, low=1)
        if len(rows) % region_length:
            extra = len(rows) % region_length
            raise RoadFormatError(
                f"the road has {len(rows)} rows, not a multiple of region_length "
                f"{region_length}: its farthest region has only {extra} of "
                f"{region_length} rows (lines {line_numbers[0]}-{line_numbers[extra - 1]})",
                line=line_numbers[0],
                column=1,
                source=source,
            )
        return cls(rows[::-1], region_length, name=name)

    @classmethod
    def from_file(cls, path: str | PathLike[str], region_length: int = 5) -> Road:
        """Read a road file; errors name the file. The road is named after its stem."""
        path = Path(path)
        try:
            text = decode_text(path.read_bytes())
        except NotUTF8Error as err:
            raise RoadFormatError(
                f"the file is not UTF-8 text ({err.reason})",
                line=err.line,
                column=err.column,
                source=str(path),
            ) from None
        return cls.from_text(text, region_length, source=str(path), name=path.stem)

    def to_text(self) -> str:
        """The road in the text format, farthest row first; ``from_text`` reads it back.

        Raises:
            ValueError: if a cell's navigability is not 0, 1 or a multiple of 1/9,
                the only values the format can write.
        """
        lines = []
        for row in range(self.length - 1, -1, -1):
            lines.append(
                "".join(
                    _cell_symbol(value, row=row, lane=lane)
                    for lane, value in enumerate(self._navigability[row])
                )
            )
        return "\n".join(lines) + "\n"

    # -- identity ------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Road):
            return NotImplemented
        return self.region_length == other.region_length and np.array_equal(
            self._navigability, other._navigability
        )

    def __hash__(self) -> int:
        return hash((self.region_length, self._navigability.shape, self._navigability.tobytes()))

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return (
            f"Road({label}{self.length} rows x {self.lanes} lanes, "
            f"{self.n_regions} regions of {self.region_length})"
        )

    def __reduce__(self):  # slots: pickle through the constructor
        return (_rebuild, (self._navigability, self.region_length, self.name))


def _rebuild(navigability: np.ndarray, region_length: int, name: str | None) -> Road:
    return Road(navigability, region_length, name=name)


def _cell_value(char: str, *, line: int, column: int, source: str | None) -> float:
    if char == _PAVED:
        return 1.0
    if char == _UNPAVED:
        return 0.0
    if char in "0123456789":
        return int(char) / _DIGIT_SCALE
    shown = "a space" if char == " " else ("a tab" if char == "\t" else repr(char))
    raise RoadFormatError(
        f"unexpected character {shown}; a cell is {_SYMBOLS}",
        line=line,
        column=column,
        source=source,
    )


def cell_symbol(value: float) -> str:
    """The text-format symbol nearest to navigability ``value``: ``.``, a digit or ``#``."""
    nearest = round(float(value) * _DIGIT_SCALE)
    if nearest >= _DIGIT_SCALE:
        return _PAVED
    if nearest <= 0:
        return _UNPAVED
    return str(nearest)


def _cell_symbol(value: float, *, row: int, lane: int) -> str:
    digit = value * _DIGIT_SCALE
    if not np.isclose(digit, round(digit), rtol=0, atol=1e-9):
        raise ParameterError(
            f"cell (row {row}, lane {lane}) has navigability {value}, which the "
            "text format cannot write (it holds 0, 1 and multiples of 1/9)"
        )
    return cell_symbol(value)
