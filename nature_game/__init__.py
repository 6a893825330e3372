"""nature-game: learning hierarchically structured strategies in a game against nature.

A framework for reproducing and extending Rosman & Ramamoorthy, "A
Game-Theoretic Procedure for Learning Hierarchically Structured Strategies"
(ICRA 2010): a driver learns primitive policies from an expert and composes
them, region by region, in a game against nature, which generates cars and
changes the terrain.

The public names (the layers they come from are drawn in ``docs/architecture.md``):

* games: :class:`MatrixGame`, a two-player matrix game (a meta-game, or a payoff file);
* roads: :class:`Road` (the text format of docs/game.md, "Roads"); built-in roads
  are in the :mod:`scenarios` package;
* the game: :class:`Rules`, the batched rules engine :class:`Engine`, and the
  PettingZoo environment :func:`env`, :class:`raw_env`, :func:`parallel_env`
  (registered as ``"nature_game/multilane-v0"``), plus the Gymnasium view
  :class:`DriverEnv`;
* policies: :class:`Policy`, nature's built-in strategies
  (:func:`nature_policy`, :mod:`nature_game.policies.nature`), :class:`RandomDriver`,
  the :class:`Expert`, learned :class:`TabularPolicy` drivers, and :func:`rollout`;
* the paper's procedure: :mod:`nature_game.learning.pipeline` (``nature-game reproduce``),
  from :mod:`~nature_game.learning.demonstrations`, :mod:`~nature_game.game.features`,
  :mod:`~nature_game.learning.mc_control`, :mod:`~nature_game.learning.mwal`,
  :mod:`~nature_game.learning.primitives`, :mod:`~nature_game.learning.composition` and
  :mod:`~nature_game.learning.assessment`.
"""

from __future__ import annotations

import gymnasium
from pettingzoo import aec_registry, register

from nature_game import multilane_v0
from nature_game.base.errors import (
    IllegalActionError,
    NatureGameError,
    ParameterError,
    RoadFormatError,
    UnknownNameError,
)
from nature_game.base.matrix_game import MatrixGame
from nature_game.envs.gym_env import DriverEnv
from nature_game.envs.multilane import env, parallel_env, raw_env
from nature_game.game.engine import Engine, Step
from nature_game.game.road import Road
from nature_game.game.rules import Rules
from nature_game.policies.expert import Expert
from nature_game.policies.nature import Nature, nature_policy
from nature_game.policies.policy import DRIVER, NATURE, Policy, RandomDriver
from nature_game.policies.rollout import driver_policy, rollout
from nature_game.policies.tabular import StateSpace, TabularPolicy

__version__ = "0.1.0"

__all__ = [
    "DRIVER",
    "ENV_ID",
    "GYM_ENV_ID",
    "NATURE",
    "DriverEnv",
    "Engine",
    "Expert",
    "IllegalActionError",
    "MatrixGame",
    "Nature",
    "NatureGameError",
    "ParameterError",
    "Policy",
    "RandomDriver",
    "Road",
    "RoadFormatError",
    "Rules",
    "StateSpace",
    "Step",
    "TabularPolicy",
    "UnknownNameError",
    "__version__",
    "driver_policy",
    "env",
    "multilane_v0",
    "nature_policy",
    "parallel_env",
    "raw_env",
    "rollout",
]

#: The environment's id in PettingZoo's registry.
ENV_ID = "nature_game/multilane-v0"
#: The Gymnasium view's id in Gymnasium's registry.
GYM_ENV_ID = "nature_game/Driver-v0"

# Registering our own environments is the package's only import-time effect.
if ENV_ID not in aec_registry:
    register("aec", ENV_ID, entry_point="nature_game.envs.multilane:env")
    register("parallel", ENV_ID, entry_point="nature_game.envs.multilane:parallel_env")
if GYM_ENV_ID not in gymnasium.registry:
    gymnasium.register(GYM_ENV_ID, entry_point="nature_game.envs.gym_env:DriverEnv")
