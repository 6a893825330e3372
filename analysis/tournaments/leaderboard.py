"""Tables derived from a tournament's summary: the leaderboard and the empirical meta-game.

Pure functions of tidy frames (the ``summary.parquet`` schema of
:mod:`analysis.tournaments.store`), returning tidy frames.

:func:`leaderboard` ranks each side's entrants by their mean payoff, per
scenario. An entrant's score in one repetition (``seed``) is its mean payoff
over all its opponents there; its score is the mean of those over the
repetitions, with a Student t confidence interval over the repetitions
(:func:`analysis.stats.confidence_interval`: one repetition gives no interval,
NaN). The repetitions are independent (every match has its own seed), the
opponents within one are not a sample, so the interval measures the learner's
luck, not the spread of its opponents.

:func:`payoff_table` is the empirical meta-game of the tournament (as in PSRO):
the mean payoff of every (driver, nature) pairing.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis.stats import confidence_interval

__all__ = ["ROLES", "leaderboard", "payoff_table"]

#: Each side: (its entrants' column, its payoff column, its regret column).
ROLES = {
    "driver": ("driver", "value", "driver_regret"),
    "nature": ("nature", "nature_value", "nature_regret"),
}


def leaderboard(
    summary: pd.DataFrame, level: float = 0.95, exploitability: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Each side's entrants ranked by mean payoff, per scenario (see the module docstring).

    Args:
        summary: the tournament's summary.
        level: the confidence intervals' level.
        exploitability: the driver entrants' exploitability per scenario (``scenario``,
            ``learner``, ``exploitability``:
            :func:`analysis.tournaments.exploitability.driver_exploitability`); ``None``
            leaves the column NaN.

    Returns:
        One row per (scenario, role, learner): ``scenario``, ``role``, ``rank`` (1 is
        best), ``learner``, ``score`` (mean payoff), ``ci_low``, ``ci_high``, ``seeds``,
        ``matches``, ``regret`` (mean final average regret), ``nash_conv`` (mean over its
        matches), ``exploitability`` (a driver entrant's on a road scenario; NaN for nature
        entrants, on payoff files and where the exact model is too large).
    """
    rows = []
    nash_conv = summary["nash_conv"].to_numpy()
    for role, (column, payoff, regret) in ROLES.items():
        per_seed = summary.groupby(["scenario", column, "seed"], sort=False)[payoff].mean()
        # each entrant's matches (row positions, in order), found once
        matches = summary.groupby(["scenario", column], sort=False).indices
        regrets = summary[regret].to_numpy()
        for (scenario, name), scores in per_seed.groupby(level=[0, 1], sort=False):
            mean, half = confidence_interval(scores.to_numpy(), level)
            mine = matches[scenario, name]
            rows.append(
                (
                    scenario,
                    role,
                    name,
                    mean,
                    mean - half,
                    mean + half,
                    len(scores),
                    len(mine),
                    float(regrets[mine].mean()),
                    float(nash_conv[mine].mean()),
                )
            )
    board = pd.DataFrame(
        rows,
        columns=[
            "scenario",
            "role",
            "learner",
            "score",
            "ci_low",
            "ci_high",
            "seeds",
            "matches",
            "regret",
            "nash_conv",
        ],
    )
    board = board.sort_values(
        ["scenario", "role", "score"], ascending=[True, True, False], kind="stable"
    )
    board.insert(2, "rank", board.groupby(["scenario", "role"]).cumcount().astype(np.int64) + 1)
    board["exploitability"] = np.nan
    if exploitability is not None:
        found = exploitability.set_index(["scenario", "learner"])["exploitability"]
        drivers = board["role"] == "driver"
        keys = pd.MultiIndex.from_arrays(
            [board.loc[drivers, "scenario"].astype(str), board.loc[drivers, "learner"].astype(str)]
        )
        board.loc[drivers, "exploitability"] = found.reindex(keys).to_numpy(dtype=np.float64)
    return board.astype({"seeds": np.int64, "matches": np.int64}).reset_index(drop=True)


def payoff_table(summary: pd.DataFrame, scenario: str, payoff: str = "value") -> pd.DataFrame:
    """The mean ``payoff`` of every (driver, nature) pairing in ``scenario``: drivers by natures."""
    rows = summary[summary["scenario"] == scenario]
    if rows.empty:
        raise ValueError(f"the summary has no matches in scenario {scenario!r}")
    table = rows.pivot_table(
        index="driver", columns="nature", values=payoff, aggfunc="mean", sort=False
    )
    return table.loc[rows["driver"].unique(), rows["nature"].unique()]
