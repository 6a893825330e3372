"""Learners for both players of a matrix game: one protocol, the driver or nature alike.

* :class:`Learner`, the protocol (full-information or bandit feedback, payoffs in a
  given range, seeded, keyword-only hyperparameters): :mod:`agents.base`;
* the built-in learners, each after its source: :mod:`agents.learners`;
* :func:`learner` and :func:`register`, the registry by name, ``"module:Class"``
  and installed plugins (entry-point group ``"nature_game.learners"``):
  :mod:`agents.registry`.

The paper's MWAL (Algorithm 1) and strategy composition (Algorithm 2) run on
these same classes; the per-step policies that play the driving game itself
live in :mod:`nature_game.policies.policy` and :mod:`nature_game.policies.nature`.
"""

from agents.base import FEEDBACK, Learner, LearnerError, learn_from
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
    paper_beta,
)
from agents.registry import BUILT_IN, ENTRY_POINT_GROUP, learner, learner_class, names, register

__all__ = [
    "BUILT_IN",
    "ENTRY_POINT_GROUP",
    "FEEDBACK",
    "BestResponse",
    "Exp3",
    "FictitiousPlay",
    "Fixed",
    "Hedge",
    "Learner",
    "LearnerError",
    "MultiplicativeWeights",
    "OptimisticHedge",
    "RegretMatching",
    "RegretMatchingPlus",
    "Uniform",
    "learn_from",
    "learner",
    "learner_class",
    "names",
    "paper_beta",
    "register",
]
