"""The argument types of the ``nature-game`` command line: one reading of each kind of value.

Every option of one kind is read by the same function here, so ``--seed -1`` or
``--games 1e9`` means the same to every command and a bad value is refused the
same way: argparse prints one line naming the option (``nature-game play: error:
argument --seed: ...``) and the command exits with status 2 before anything runs.

* an **integer** is written in digits (``1000``, ``1_000``) or, when that is
  unambiguous, in scientific or decimal notation of a whole number (``1e9``,
  ``2.0``); ``1.5``, ``1e-3``, ``nan`` or ``inf`` are refused, not rounded;
* a **seed** is such an integer in ``0 .. 2**63 - 1`` (numpy's ``SeedSequence``
  refuses negative seeds, and every table stores a seed as an int64);
* a **probability** is a number in ``[0, 1]`` (not NaN);
* a **duration** is a positive, finite number of seconds;
* a **list of names** (``R1,R3``) names at least one, no empty one (``R1,,R3``) and none
  twice;
* a **file to write** (a PNG image, a CSV table) is a path with that extension whose folder
  exists and is writable, and not a folder itself.

Example:
    >>> integer("1e9"), integer("1_000"), seed("7")
    (1000000000, 1000, 7)
    >>> integer("1.5")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be an integer, not '1.5'
"""

from __future__ import annotations

import argparse
import decimal
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from nature_game.base import checks, plugins
from nature_game.base.errors import ParameterError

__all__ = [
    "SEED_MAX",
    "OneLineParser",
    "csv_file",
    "integer",
    "names",
    "png_file",
    "positive",
    "probabilities",
    "probability",
    "seconds",
    "seed",
]

#: The largest seed: every table stores seeds as int64.
SEED_MAX = 2**63 - 1
#: The largest power of ten an integer may be written with (``1e30`` has 31 digits); more
#: digits than this are no size any run could have, and reading them would take long.
_MAX_EXPONENT = 30


def integer(text: str) -> int:
    """An integer written in digits, or a whole number in decimal or scientific notation.

    Raises:
        argparse.ArgumentTypeError: for anything else (a fraction, NaN, infinity, a word).
    """
    cleaned = text.strip()
    try:
        return int(cleaned)
    except ValueError:
        pass
    try:
        value = decimal.Decimal(cleaned)
    except decimal.InvalidOperation:
        raise argparse.ArgumentTypeError(f"must be an integer, not {text!r}") from None
    if not value.is_finite() or value.adjusted() > _MAX_EXPONENT:
        raise argparse.ArgumentTypeError(f"must be an integer, not {text!r}")
    if value != value.to_integral_value():
        raise argparse.ArgumentTypeError(f"must be an integer, not {text!r}")
    return int(value)


def positive(text: str) -> int:
    """A positive integer (:func:`integer`, :func:`nature_game.base.checks.positive_integer`)."""
    value = _integer(text, "a positive integer")
    return _argument(checks.positive_integer, value)


def seed(text: str) -> int:
    """A master seed: an integer (:func:`integer`) in ``0 .. SEED_MAX``."""
    what = "a seed, an integer in 0..2**63-1"
    value = _integer(text, what)
    return _argument(checks.integer, value, low=0, high=SEED_MAX, what=what)


def _integer(text: str, what: str) -> int:
    try:
        return integer(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"must be {what}, not {text!r}") from None


def _argument(check: Callable[..., int], value: int, **options: Any) -> int:
    """``check(None, value, **options)``, a :mod:`~nature_game.base.checks` check, for argparse.

    The check's refusal, ``must be ..., not VALUE``, becomes argparse's error, which names
    the option.
    """
    try:
        return check(None, value, **options)
    except ParameterError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def probability(text: str) -> float:
    """A number in ``[0, 1]``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], not {text!r}") from None
    if not checks.is_probability(value):
        raise argparse.ArgumentTypeError(f"must be in [0, 1], not {text}")
    return value


def probabilities(text: str) -> list[float]:
    """A comma-separated list of distinct numbers in ``[0, 1]`` (budgets: ``0.5,1``)."""
    values = [probability(item) for item in names(text)]
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"names a number more than once: {text!r}")
    return values


def seconds(text: str) -> float:
    """A duration: a positive, finite number of seconds."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not checks.is_positive(value):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, not {text!r}")
    return value


def names(text: str) -> list[str]:
    """A comma-separated list of names (roads, policies, strategies): at least one, none empty.

    A comma inside parentheses belongs to a name's keyword arguments
    (``mymod:Blocker(p=0.5, q=1)``, :func:`nature_game.base.plugins.split_specs`).
    """
    items = plugins.split_specs(text)
    if items is None:
        raise argparse.ArgumentTypeError(f"has unbalanced parentheses: {text!r}")
    if not any(items):
        raise argparse.ArgumentTypeError(f"names nothing: {text!r}; give NAME,NAME,...")
    if not all(items):
        raise argparse.ArgumentTypeError(f"has an empty name: {text!r}; give NAME,NAME,...")
    twice = sorted({item for item in items if items.count(item) > 1})
    if twice:
        raise argparse.ArgumentTypeError(f"names {', '.join(twice)} more than once: {text!r}")
    return items


def _file_to_write(text: str, suffix: str, kind: str) -> Path:
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(
            f"{text} is a directory; give a file name ending in {suffix}"
        )
    if path.suffix.lower() != suffix:
        raise argparse.ArgumentTypeError(f"{text}: it is written as {kind}, name it *{suffix}")
    folder = path.parent
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text}: the folder {folder} is not writable")
    return path


def png_file(text: str) -> Path:
    """The path of a PNG image to write: ends in ``.png``, its folder exists and is writable."""
    return _file_to_write(text, ".png", "PNG")


def csv_file(text: str) -> Path:
    """The path of a CSV table to write: ends in ``.csv``, its folder exists and is writable."""
    return _file_to_write(text, ".csv", "CSV")


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line: what is wrong, and where to read more.

    argparse prints the whole usage before its error; here the error names the
    command and the option, and points to ``--help``. The exit status stays 2.
    Subcommands made with ``add_subparsers`` are of this class too.
    """

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see PROG --help)`` on standard error and exit with 2."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_scheduler_options(parser: argparse.ArgumentParser, runs: str) -> None:
    """``--scheduler`` and ``--scheduler-timeout``, for a command that ``runs`` on Dask."""
    parser.add_argument(
        "--scheduler",
        metavar="ADDR",
        help=f"{runs} on the Dask cluster of this scheduler (e.g. tcp://host:8786)",
    )
    parser.add_argument(
        "--scheduler-timeout",
        type=seconds,
        metavar="S",
        help="seconds the scheduler has to answer, and to have a worker "
        "(analysis.tournaments.run.CONNECT_TIMEOUT, 10)",
    )
