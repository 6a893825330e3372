"""Learners by name: the built-ins, ``"module:Class"`` and installed plugins.

``learner("hedge", eta=0.1)`` makes a built-in learner (:data:`BUILT_IN`, names
in snake case); ``learner("mypkg.mod:MyLearner", ...)`` imports the user's
class first; an installed package can offer learners under the entry-point
group ``"nature_game.learners"``. :func:`register` adds a class at run time.
Unknown names and parameters are refused, listing what is known.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from agents.base import Learner, _keyword_only, raise_foreign
from agents.learners import (
    BestResponse,
    Exp3,
    FictitiousPlay,
    Fixed,
    Hedge,
    MultiplicativeWeights,
    OptimisticHedge,
    RegretMatching,
    RegretMatchingPlus,
    Uniform,
)
from nature_game.base import plugins
from nature_game.base.errors import ParameterError, UnknownNameError

__all__ = [
    "BUILT_IN",
    "ENTRY_POINT_GROUP",
    "learner",
    "learner_class",
    "make",
    "names",
    "register",
]

#: The entry-point group where installed packages offer learners.
ENTRY_POINT_GROUP = "nature_game.learners"

#: The built-in learners, by name.
BUILT_IN: dict[str, type[Learner]] = {
    cls.name: cls
    for cls in (
        MultiplicativeWeights,
        Hedge,
        OptimisticHedge,
        RegretMatching,
        RegretMatchingPlus,
        FictitiousPlay,
        Exp3,
        BestResponse,
        Uniform,
        Fixed,
    )
}
_REGISTRY: dict[str, type[Learner]] = dict(BUILT_IN)


def register(cls: type[Learner], *, name: str | None = None) -> type[Learner]:
    """Register a learner class under ``name`` (default: its ``name``); usable as a decorator."""
    _check_class(cls, repr(cls))
    _REGISTRY[name or cls.name] = cls
    return cls


def names() -> list[str]:
    """Every registered learner's name, the built-ins first, then installed plugins."""
    return list(_REGISTRY) + [
        n for n in plugins.entry_point_names(ENTRY_POINT_GROUP) if n not in _REGISTRY
    ]


def _check_class(cls: object, spec: str) -> type[Learner]:
    if not (inspect.isclass(cls) and issubclass(cls, Learner)):
        raise plugins.PluginError(
            f"{spec} is not a learner: a learner is a subclass of agents.Learner "
            "(see agents/base.py for the protocol)"
        )
    if cls.feedback not in ("full", "bandit"):
        raise plugins.PluginError(
            f"{spec}: feedback must be 'full' or 'bandit', not {cls.feedback!r}"
        )
    return cls


def learner_class(spec: str) -> type[Learner]:
    """The class a learner name or ``"module:Class"`` stands for."""
    if spec in _REGISTRY:
        return _REGISTRY[spec]
    if plugins.is_import_path(spec):
        return _check_class(plugins.load(spec, "learner"), spec)
    found = plugins.entry_point(ENTRY_POINT_GROUP, spec, "learner")
    if found is not None:
        return _check_class(found, spec)
    raise UnknownNameError("learner", spec, [*names(), "module:Class"])


def learner(spec: str | Learner, **params: Any) -> Learner:
    """A learner: by name (``learner("hedge", eta=0.1)``), by ``"module:Class"``, or as given.

    Raises:
        UnknownNameError: for a name that is not registered, listing the known ones.
        ParameterError: for a parameter the learner does not take.
        PluginError: for a user class that cannot be imported or is not a learner.
        LearnerError: for a learner whose ``__init__`` raises (naming it).
    """
    if isinstance(spec, Learner):
        if params:
            raise ParameterError(f"{spec!r} is already made: give no parameters")
        return spec
    return make(spec, params)


def make(spec: str, params: Mapping[str, Any], *, entrant: str | None = None) -> Learner:
    """The learner ``spec`` with ``params``, named ``entrant`` in every error it causes.

    Args:
        spec: a learner's name or ``"module:Class"``.
        params: its hyperparameters.
        entrant: the learner as the user wrote it (a tournament's entrant text); by
            default ``spec`` with ``params``, as in ``hedge(eta=0.1)``.

    Raises:
        The errors of :func:`learner`.
    """
    if entrant is None:
        written = ", ".join(f"{k}={v!r}" for k, v in params.items())
        entrant = f"{spec}({written})" if params else spec
    cls = learner_class(spec)
    accepted = _keyword_only(cls.__init__)
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ParameterError(
            f"learner {spec!r} takes {', '.join(accepted)}; not {', '.join(unknown)}"
        )
    try:
        made = cls(**params)
    except Exception as err:
        raise_foreign(err, entrant, "constructing")
    made._entrant = entrant
    return made
