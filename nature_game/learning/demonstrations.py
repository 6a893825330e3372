"""The expert's demonstrations: recorded trajectories (a tidy frame) and their mu_E.

A demonstrations frame has one row per game and time step ``t`` (``t = 0`` is
the start state), with the columns of :data:`COLUMNS`:

==============  ==============================================================
``road``        the road's name
``game``        the game (episode), from 0
``t``           the time step, 0 .. n, contiguous within a game
``row``         the driver's row at ``t``
``lane``        the driver's lane at ``t``
``action``      the action that led to ``t`` (0 left, 1 stay, 2 right); missing at ``t = 0``
``reward``      the reward of that step; 0 at ``t = 0``
``deviation``   1 if the driver's cell at ``t`` is unpaved
``collision``   1 if the step into ``t`` was a collision; 0 at ``t = 0``
``distance_l``  the distance to the car in lane ``l`` seen at ``t`` (``H + 1``: none)
==============  ==============================================================

:func:`record` plays the expert (or any driver) and writes such a frame;
:func:`load` reads one back from Parquet, refusing a malformed file with the
file, column and row of the problem, so that a user can bring demonstrations
of their own; :func:`expert_feature_expectations` turns a frame into
``mu_E``, the discounted feature expectations that MWAL matches.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from nature_game.base.errors import NatureGameError
from nature_game.game.features import FeatureExpectations, FeatureMap, feature_map
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import Policy

__all__ = [
    "COLUMNS",
    "DemonstrationsError",
    "expert_feature_expectations",
    "load",
    "record",
    "save",
]

#: The columns every demonstrations frame has (then ``distance_0`` .. ``distance_{W-1}``).
COLUMNS = ("road", "game", "t", "row", "lane", "action", "reward", "deviation", "collision")
_REQUIRED = ("road", "game", "t", "lane", "deviation", "collision")


class DemonstrationsError(NatureGameError, ValueError):
    """Demonstrations that cannot be read or used, with the file and the problem."""


def record(
    driver: Policy,
    nature: Policy,
    rules: Rules,
    *,
    road: str,
    games: int,
    steps: int,
    seed: np.random.SeedSequence,
) -> pd.DataFrame:
    """Play ``games`` games of ``steps`` steps; return their trajectories (the module's frame)."""
    episodes = Episodes(rules, nature, driver, games=games, seed=seed)
    engine = episodes.engine
    shape = (steps + 1, games)
    row, lane = np.empty(shape, np.int64), np.empty(shape, np.int64)
    action, reward = np.full(shape, -1, np.int64), np.zeros(shape)
    deviation, collision = np.zeros(shape, bool), np.zeros(shape, bool)
    distance = np.empty((steps + 1, games, rules.lanes), np.int64)
    row[0], lane[0], distance[0] = engine.row, engine.lane, engine.distance
    deviation[0] = ~rules.road.paved[engine.row, engine.lane]
    for t, (_, chosen, step) in enumerate(episodes.play(steps), start=1):
        row[t], lane[t], action[t], reward[t] = step.row, step.lane, chosen, step.reward
        deviation[t], collision[t] = step.deviation, step.collision
        distance[t] = engine.distance
    frame = pd.DataFrame(
        {
            "road": pd.Categorical([road] * (games * (steps + 1))),
            "game": np.tile(np.arange(games), steps + 1),
            "t": np.repeat(np.arange(steps + 1), games),
            "row": row.ravel(),
            "lane": lane.ravel(),
            "action": pd.array(np.where(action.ravel() < 0, pd.NA, action.ravel()), dtype="Int64"),
            "reward": reward.ravel(),
            "deviation": deviation.ravel().astype(np.int8),
            "collision": collision.ravel().astype(np.int8),
        }
    )
    for l in range(rules.lanes):  # noqa: E741 - l is the lane
        frame[f"distance_{l}"] = distance[:, :, l].ravel()
    return frame.sort_values(["game", "t"], kind="stable").reset_index(drop=True)


def save(frame: pd.DataFrame, path: str | PathLike[str]) -> Path:
    """Write a demonstrations frame to Parquet (atomically); return the path."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    frame.to_parquet(tmp, index=False)
    tmp.replace(path)
    return path


def load(path: str | PathLike[str]) -> pd.DataFrame:
    """Read demonstrations from a Parquet file and check them.

    Raises:
        DemonstrationsError: for a missing or unreadable file, a missing
            column, a value of the wrong kind or out of range, or time steps
            that do not run 0, 1, 2, ... within a game.
    """
    path = Path(path)
    if not path.is_file():
        raise DemonstrationsError(f"{path}: no such demonstrations file")
    try:
        frame = pd.read_parquet(path)
    except Exception as err:  # pyarrow raises many kinds of error for a bad file
        raise DemonstrationsError(f"{path}: not a readable Parquet file ({err})") from None
    check(frame, source=str(path))
    return frame


def check(frame: pd.DataFrame, *, source: str = "demonstrations") -> None:
    """Refuse a frame that is not a demonstrations frame, saying where and why."""
    missing = [c for c in _REQUIRED if c not in frame.columns]
    if missing:
        raise DemonstrationsError(
            f"{source}: missing column(s) {', '.join(missing)}; demonstrations need "
            f"{', '.join(_REQUIRED)}"
        )
    if frame.empty:
        raise DemonstrationsError(f"{source}: no rows")
    for column in ("game", "t", "lane", "deviation", "collision"):
        values = frame[column]
        if values.isna().any() or not pd.api.types.is_integer_dtype(values):
            bad = int(np.flatnonzero(values.isna().to_numpy())[0]) if values.isna().any() else None
            where = f" (row {bad})" if bad is not None else ""
            raise DemonstrationsError(f"{source}: column {column!r} must hold integers{where}")
    for column in ("deviation", "collision"):
        bad = np.flatnonzero(~frame[column].isin([0, 1]).to_numpy())
        if bad.size:
            raise DemonstrationsError(
                f"{source}: column {column!r} must be 0 or 1; row {int(bad[0])} holds "
                f"{frame[column].iloc[bad[0]]!r}"
            )
    bad = np.flatnonzero((frame["lane"] < 0).to_numpy())
    if bad.size:
        raise DemonstrationsError(f"{source}: row {int(bad[0])} has a negative lane")
    for (road, game), group in frame.groupby(["road", "game"], sort=False, observed=True):
        t = np.sort(group["t"].to_numpy())
        if not np.array_equal(t, np.arange(len(t))):
            raise DemonstrationsError(
                f"{source}: game {game} of road {road!r} has time steps that do not run "
                "0, 1, 2, ... without gaps or repeats"
            )


def expert_feature_expectations(
    frame: pd.DataFrame,
    road: str,
    rules: Rules,
    features: str | FeatureMap,
    *,
    gamma: float,
    source: str = "demonstrations",
) -> FeatureExpectations:
    """``mu_E``: the discounted feature expectations of the demonstrations on ``road``.

    Each game gives ``sum_t gamma^t phi(s_t)`` over its recorded steps; ``mu_E``
    is their mean and ``se`` its standard error.

    Raises:
        DemonstrationsError: if there are no demonstrations on ``road``, or
            they use lanes the road does not have.
    """
    fmap = feature_map(features)
    games = frame[frame["road"].astype(str) == road]
    if games.empty:
        known = sorted(frame["road"].astype(str).unique())
        raise DemonstrationsError(f"{source}: no demonstrations on road {road!r} (it has {known})")
    if games["lane"].max() >= rules.lanes:
        raise DemonstrationsError(
            f"{source}: demonstrations on {road!r} use lane {int(games['lane'].max())}, but the "
            f"road has {rules.lanes} lanes"
        )
    games = games.sort_values(["game", "t"])
    phi = fmap.values(
        games["lane"].to_numpy(),
        games["deviation"].to_numpy() == 0,
        games["collision"].to_numpy() == 1,
        rules.lanes,
    )
    discount = gamma ** games["t"].to_numpy(dtype=np.float64)
    sums = pd.DataFrame(phi * discount[:, None]).groupby(games["game"].to_numpy()).sum().to_numpy()
    n = len(sums)
    se = sums.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(sums.shape[1], np.nan)
    return FeatureExpectations(fmap.names(rules.lanes), sums.mean(axis=0), se, n, gamma)
