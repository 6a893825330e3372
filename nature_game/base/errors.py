"""The errors nature-game raises for bad input.

Every error a user can provoke with bad input (a malformed road, an illegal
action, an unknown name) is a :class:`NatureGameError`, so a script can catch
them all in one place and the command line can print them without a
traceback. Each also derives from the built-in exception a Python user would
expect (``ValueError``, ``LookupError``), so ``except ValueError`` keeps
working.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "IllegalActionError",
    "NatureGameError",
    "ParameterError",
    "RoadFormatError",
    "SolverError",
    "UnknownNameError",
]


class NatureGameError(Exception):
    """Base class of every error caused by bad input to nature-game."""


class ParameterError(NatureGameError, ValueError):
    """A parameter, option or file argument that is out of range or malformed."""


class RoadFormatError(NatureGameError, ValueError):
    """A road text (docs/game.md, "Roads") that cannot be read.

    Attributes:
        source: the file the text came from, or ``None`` for a string.
        line: the 1-based line of the text where the problem is.
        column: the 1-based column of that line.
        problem: what is wrong, without the location.
    """

    def __init__(self, problem: str, *, line: int, column: int, source: str | None = None) -> None:
        self.problem = problem
        self.line = line
        self.column = column
        self.source = source
        where = f"{source}, " if source is not None else ""
        super().__init__(f"{where}line {line}, column {column}: {problem}")


class SolverError(NatureGameError, ArithmeticError):
    """An exact solver that could not answer: its own check failed (rounding, not a guess).

    Raised where a computation on a valid input stops rather than give an answer it cannot
    stand behind (a state's matrix game that neither the compiled simplex nor HiGHS could
    solve with a certified answer, say); the message says where. Not bad input, but said
    in one line all the same.
    """


class IllegalActionError(NatureGameError, ValueError):
    """An action that the rules (or the action mask) rule out."""


class UnknownNameError(NatureGameError, LookupError):
    """A name (road, strategy, policy) that is not known.

    The message lists the names that are known, so the user can pick one.
    """

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        super().__init__(f"unknown {kind} {name!r}; the known ones are: {', '.join(self.known)}")

    def __str__(self) -> str:  # LookupError would quote the message
        return str(self.args[0])
