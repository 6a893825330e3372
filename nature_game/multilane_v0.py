"""The versioned name of the multi-lane driving environment (PettingZoo's convention).

``from nature_game import multilane_v0; multilane_v0.env(road="fig4")``. The
documentation is in :mod:`nature_game.envs.multilane`; a change to the dynamics,
spaces or rewards bumps the version.
"""

from nature_game.envs.multilane import env, parallel_env, raw_env

__all__ = ["env", "parallel_env", "raw_env"]
