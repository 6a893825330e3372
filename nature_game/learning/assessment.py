"""Assessment (the paper's section III.C, figures 7 and 8): policies on roads, per step.

"When running a policy on a road, two averages were generated: the average
number of times the policy deviated from paved road per time step (the
accuracy), and the average number of collisions per time step." Every policy
drives each road for ``steps`` time steps (4,500 in the paper) in each of
``seeds`` independent games against nature (by default the paper's), all of
them at once on the batched engine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pandas as pd

from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import Policy
from nature_game.policies.stacked import Assigned

__all__ = ["ASSESSMENT_COLUMNS", "assess"]

#: The columns of the assessment table (docs/interface.md).
ASSESSMENT_COLUMNS = (
    "road",
    "policy",
    "seed",
    "steps",
    "deviations_per_step",
    "collisions_per_step",
)


def assess(
    policies: Mapping[str, Policy],
    rules: Rules,
    nature: Callable[[], Policy],
    *,
    road: str,
    steps: int = 4500,
    seeds: int = 10,
    seed: np.random.SeedSequence,
) -> pd.DataFrame:
    """Every policy on the road of ``rules`` for ``steps`` steps, in ``seeds`` games each.

    Returns:
        One row per policy and seed (the columns of :data:`ASSESSMENT_COLUMNS`).
    """
    if steps < 1 or seeds < 1:
        raise ParameterError(f"steps and seeds must be positive, not {steps}, {seeds}")
    names = list(policies)
    driver = Assigned([policies[name] for name in names], np.repeat(np.arange(len(names)), seeds))
    games = seeds * len(names)
    episodes = Episodes(rules, nature(), driver, games=games, seed=seed)
    deviations = np.zeros(games, dtype=np.int64)
    collisions = np.zeros(games, dtype=np.int64)
    if episodes.compiled:  # tabular policies and composites: one kernel a step, the same games
        for step in episodes.play_states(steps):
            deviations += ~step.paved
            collisions += step.collision
    else:
        for _, _, step in episodes.play(steps):
            deviations += step.deviation
            collisions += step.collision
    return pd.DataFrame(
        {
            "road": road,
            "policy": np.repeat(names, seeds),
            "seed": np.tile(np.arange(seeds), len(names)),
            "steps": steps,
            "deviations_per_step": deviations / steps,
            "collisions_per_step": collisions / steps,
        }
    )
