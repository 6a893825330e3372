"""The argument checks: one statement of what an integer, a number, a probability or a flag is.

Every argument of the project's functions and classes is checked by these, so a value
means the same thing wherever it is given:

* an **integer** is a Python ``int`` or a numpy integer, never a ``bool`` (``True`` is an
  ``int`` to Python, but ``horizon=True`` is a mistake, not a 1);
* a **number** is an integer, a Python ``float`` or a numpy float, never a ``bool``;
  a **finite** one is neither NaN nor infinite;
* a **probability** is a number in ``[0, 1]`` (NaN is not);
* a **flag** is ``True`` or ``False`` (not ``1``, not ``"yes"``).

The predicates (:func:`is_integer`, :func:`is_number`, :func:`is_finite`, :func:`is_positive`,
:func:`is_probability`) say whether a value is one; the checks (:func:`integer`,
:func:`positive_integer`, :func:`finite`, :func:`positive`, :func:`probability`,
:func:`flag`) refuse one that is not with a :class:`~nature_game.base.errors.ParameterError`
of one line, ``NAME must be WHAT, not VALUE``, and return it as the Python ``int``,
``float`` or ``bool`` it stands for.

Example:
    >>> import numpy as np
    >>> is_integer(3), is_integer(np.int8(3)), is_integer(True), is_integer(3.0)
    (True, True, False, False)
    >>> integer("horizon", np.int64(5), low=1, high=100)
    5
    >>> integer("horizon", 2.5, low=1, high=100)
    Traceback (most recent call last):
    ...
    nature_game.base.errors.ParameterError: horizon must be an integer, not 2.5
    >>> integer("horizon", 0, low=1, high=100)
    Traceback (most recent call last):
    ...
    nature_game.base.errors.ParameterError: horizon must be in 1..100, not 0
    >>> positive_integer("steps", True)
    Traceback (most recent call last):
    ...
    nature_game.base.errors.ParameterError: steps must be a positive integer, not True
    >>> finite("paved_reward", float("nan"))
    Traceback (most recent call last):
    ...
    nature_game.base.errors.ParameterError: paved_reward must be a finite number, not nan
    >>> probability("epsilon", 1), flag("terrain_control", np.True_)
    (1.0, True)
"""

from __future__ import annotations

import math
from typing import NoReturn

import numpy as np

from nature_game.base.errors import ParameterError

__all__ = [
    "finite",
    "flag",
    "integer",
    "is_finite",
    "is_integer",
    "is_number",
    "is_positive",
    "is_probability",
    "positive",
    "positive_integer",
    "probability",
]


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer: an ``int`` or a numpy integer, not a ``bool``."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def is_number(value: object) -> bool:
    """Whether ``value`` is a real number: an integer (:func:`is_integer`) or a float.

    A float is a Python ``float`` or a numpy float; a ``bool`` is not a number.
    """
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def is_finite(value: object) -> bool:
    """Whether ``value`` is a number (:func:`is_number`) that is neither NaN nor infinite.

    An integer too large for a float (``10**400``) is not: it would be infinite as one.
    """
    if not is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int past the largest float
        return False


def is_positive(value: object) -> bool:
    """Whether ``value`` is a finite number (:func:`is_finite`) above 0."""
    return is_finite(value) and value > 0


def is_probability(value: object) -> bool:
    """Whether ``value`` is a number (:func:`is_number`) in ``[0, 1]``; NaN is not."""
    return is_number(value) and 0 <= value <= 1


def integer(
    name: str | None,
    value: object,
    *,
    low: int | None = None,
    high: int | None = None,
    what: str | None = None,
) -> int:
    """``value`` as an ``int``, refused unless it is an integer in ``low .. high``.

    Args:
        name: what the value is, the start of the message; ``None`` for a message that
            starts at ``must`` (for a caller that names the value itself, as argparse
            names the option).
        value: the value to check.
        low: the smallest value allowed (none if ``None``).
        high: the largest value allowed (none if ``None``).
        what: what the value must be, for one message for every refusal
            (``NAME must be WHAT, not VALUE``); without it a value that is not an
            integer is told ``must be an integer`` and one out of range is told the range
            (``must be in LOW..HIGH``, ``must be at least LOW``, ``must be at most HIGH``).

    Returns:
        ``int(value)``.

    Raises:
        ParameterError: for a value that is not an integer (:func:`is_integer`) or that
            is out of range.
    """
    if not is_integer(value):
        _refuse(name, what or "an integer", repr(value))
    if (low is not None and value < low) or (high is not None and value > high):
        if what is not None:
            _refuse(name, what, repr(value))
        _refuse(name, _range(low, high), str(value))
    return int(value)


def positive_integer(name: str | None, value: object) -> int:
    """``value`` as an ``int``, refused unless it is an integer of at least 1.

    Raises:
        ParameterError: ``NAME must be a positive integer, not VALUE``.
    """
    return integer(name, value, low=1, what="a positive integer")


def finite(name: str, value: object) -> float:
    """``value`` as a ``float``, refused unless it is a finite number (:func:`is_finite`).

    Raises:
        ParameterError: ``NAME must be a finite number, not VALUE``.
    """
    if not is_finite(value):
        _refuse(name, "a finite number", repr(value))
    return float(value)


def positive(name: str, value: object) -> float:
    """``value`` as a ``float``, refused unless it is a finite number above 0.

    Raises:
        ParameterError: ``NAME must be a finite number, not VALUE`` (:func:`finite`), or
            ``NAME must be positive, not VALUE`` for one at or below 0.
    """
    number = finite(name, value)
    if not is_positive(number):
        _refuse(name, "positive", str(value))
    return number


def probability(name: str, value: object) -> float:
    """``value`` as a ``float``, refused unless it is a probability (:func:`is_probability`).

    Raises:
        ParameterError: ``NAME must be in [0, 1], not VALUE``.
    """
    if not is_probability(value):
        _refuse(name, "in [0, 1]", repr(value))
    return float(value)


def flag(name: str, value: object) -> bool:
    """``value`` as a ``bool``, refused unless it is ``True`` or ``False`` (numpy's too).

    Raises:
        ParameterError: ``NAME must be True or False, not VALUE``.
    """
    if not isinstance(value, bool | np.bool_):
        _refuse(name, "True or False", repr(value))
    return bool(value)


def _range(low: int | None, high: int | None) -> str:
    """The range ``low .. high`` in words: ``in LOW..HIGH``, ``at least LOW``, ``at most HIGH``."""
    if low is None:
        return f"at most {high}"
    if high is None:
        return f"at least {low}"
    return f"in {low}..{high}"


def _refuse(name: str | None, what: str, shown: str) -> NoReturn:
    """Raise ``NAME must be WHAT, not SHOWN`` (``must be WHAT, not SHOWN`` without a name)."""
    message = f"must be {what}, not {shown}"
    raise ParameterError(message if name is None else f"{name} {message}")
