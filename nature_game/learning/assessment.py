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

from nature_game import exact
from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.learning.composition import CompositePolicy
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import Policy, faces_its_driver
from nature_game.policies.stacked import Assigned, faced
from nature_game.policies.tabular import TabularPolicy

__all__ = ["ASSESSMENT_COLUMNS", "EXPLOITABILITY_COLUMNS", "assess", "exploitabilities"]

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
    opponent = nature()
    if faces_its_driver(opponent):  # each policy's games against nature's answer to it
        opponent = faced([opponent], driver.policies, np.zeros(games), driver.which)
    episodes = Episodes(rules, opponent, driver, games=games, seed=seed)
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


#: The columns of the exploitability table (docs/interface.md).
EXPLOITABILITY_COLUMNS = (
    "road",
    "policy",
    "budget",
    "gamma",
    "value_reference",
    "value_best_response",
    "exploitability",
    "residual",
    "exploitability_low",
    "exploitability_high",
)


def _is_switch(policy: Policy) -> bool:
    return isinstance(policy, CompositePolicy) and policy.mode == "switch"


def _switch_row(
    composite: CompositePolicy,
    policies: Mapping[str, Policy],
    rules: Rules,
    budget: float,
    gamma: float,
) -> tuple[float, ...]:
    """The switch composite's numbers: the blind nature's, and the bracket.

    :func:`nature_game.exact.switch_exploitability`, its blind nature tried from the
    responses to the composite's prior mixture and to every mixture composite of the same
    weights among ``policies``.
    """
    primitives = [TabularPolicy(table, composite.space) for table in composite.tables]
    same = [
        p
        for p in policies.values()
        if isinstance(p, CompositePolicy)
        and p.mode == "mixture"
        and np.array_equal(p.weights, composite.weights)
    ]
    found = exact.switch_exploitability(
        rules, primitives, composite.weights, budget=budget, gamma=gamma, start_from=same
    )
    return (
        found.budget,
        found.gamma,
        found.value_reference,
        found.value_blind,
        found.exploitability_low,
        found.residual,
        found.exploitability_low,
        found.exploitability_high,
    )


def exploitabilities(
    policies: Mapping[str, Policy],
    rules: Rules,
    *,
    road: str,
    budgets: tuple[float, ...] = (0.5, 1.0),
    gamma: float = 0.9,
) -> pd.DataFrame:
    """Each policy's exploitability on the road of ``rules``, at each budget (exact).

    :func:`nature_game.exact.exploitability`: the policy's normalised discounted value
    against the paper's ``mixture`` at ``p = budget`` and against nature's exact best
    response in the class of that budget, and their difference, for a policy with action
    probabilities in every state (the expert, a tabular primitive, the mixture composite,
    the random driver); its ``exploitability_low`` and ``exploitability_high`` are its
    ``exploitability``. The ``switch`` composite has none (what it does depends on the
    primitive it drew): :func:`nature_game.exact.switch_exploitability` brackets it, its
    ``value_best_response`` and ``exploitability`` those of the best nature found that sees
    only the state (``exploitability_low``), ``exploitability_high`` that of nature seeing
    the draw too, ``residual`` the latter's.

    Returns:
        One row per policy and budget (:data:`EXPLOITABILITY_COLUMNS`).

    Raises:
        ParameterError: for a policy without action probabilities, a budget outside
            ``[0, 1]``, or a road whose exact model is too large (the model's error).
    """
    rows = []
    for name, policy in policies.items():
        for budget in budgets:
            if _is_switch(policy):
                rows.append((road, name, *_switch_row(policy, policies, rules, budget, gamma)))
                continue
            found = exact.exploitability(rules, policy, budget=budget, gamma=gamma)
            rows.append(
                (
                    road,
                    name,
                    found.budget,
                    found.gamma,
                    found.value_reference,
                    found.value_best_response,
                    found.exploitability,
                    found.residual,
                    found.exploitability,
                    found.exploitability,
                )
            )
    return pd.DataFrame(rows, columns=list(EXPLOITABILITY_COLUMNS))
