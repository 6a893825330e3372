"""Repeated play of a driver learner against a nature learner on matrix games, as tidy frames.

Each round ``t`` both learners play their strategies ``x_t`` and ``y_t`` (and
draw actions ``a_t``, ``b_t`` from them). With ``payoffs="expected"`` a
full-information learner is told its payoff vector against the opponent's
mixed strategy (``A y_t`` for the row player, ``B^T x_t`` for the column
player); with ``payoffs="sampled"``, against the opponent's drawn action
(``A[:, b_t]``, ``B[a_t, :]``). A bandit learner only ever learns the payoff
of its own drawn action against the opponent's (``A[a_t, b_t]``).

The log records, per logged round: the value ``x_t^T A y_t``; each player's
average external regret ``(max_i sum_s u_s(i) - sum_s u_s . p_s) / t`` in the
expected payoffs; each learner's theoretical bound on it (``regret_bound / t``,
NaN where none is known); and the NashConv and exploitability of the average
strategies (:mod:`analysis.equilibrium`).

:func:`play_matches` plays many matches at once: every copy of a learner's rule
(across all matches, as driver or as nature) runs in one
:class:`agents.base.Batch`, the payoffs of all matches in one stacked product.
Each player draws from its own random stream (seeded from its match's seed),
so a match's results do not depend on which matches it is played with:
:func:`self_play` is :func:`play_matches` of one match.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from agents import Learner
from agents import learner as make_learner
from agents.base import Batch, choose
from analysis.equilibrium import nash_conv
from nature_game.errors import ParameterError
from nature_game.metagame import MatrixGame

__all__ = ["Match", "SelfPlay", "play_matches", "self_play"]

_BLOCK = 256  # uniforms drawn at a time for each player


@dataclass(frozen=True)
class Match:
    """One repeated game: ``driver`` (rows) against ``nature`` (columns) on ``game``.

    Attributes:
        game: the matrix game.
        driver: the row player's learner (its hyperparameters; copies play).
        nature: the column player's learner.
        seed: seeds both players (``seed.spawn(2)``: driver, nature).
    """

    game: MatrixGame
    driver: Learner
    nature: Learner
    seed: np.random.SeedSequence


@dataclass
class SelfPlay:
    """The result of one match.

    Attributes:
        game: the game played.
        driver: the row player's learner (reset for the game; the play ran on copies).
        nature: the column player's learner.
        log: one row per logged round: ``t``, ``value``, ``driver_regret``,
            ``nature_regret``, ``driver_bound``, ``nature_bound``, ``nash_conv``,
            ``exploitability``.
        strategies: one row per logged round, player and strategy: ``t``,
            ``player``, ``strategy``, ``current``, ``average``.
        mean_value: the driver's mean payoff ``x_t^T A y_t`` over all rounds.
    """

    game: MatrixGame
    driver: Learner
    nature: Learner
    log: pd.DataFrame
    strategies: pd.DataFrame
    mean_value: float

    def regret_curves(self) -> pd.DataFrame:
        """The regret curves in long form: ``t``, ``player``, ``regret``, ``bound``."""
        frames = [
            pd.DataFrame(
                {
                    "t": self.log["t"],
                    "player": player,
                    "regret": self.log[f"{player}_regret"],
                    "bound": self.log[f"{player}_bound"],
                }
            )
            for player in ("driver", "nature")
        ]
        return pd.concat(frames, ignore_index=True)

    def final(self, player: str, which: str = "average") -> np.ndarray:
        """A player's final ``"average"`` or ``"current"`` strategy."""
        last = self.strategies["t"] == self.strategies["t"].max()
        return self.strategies[last & (self.strategies["player"] == player)][which].to_numpy()


def _range(values: np.ndarray) -> tuple[float, float]:
    low, high = float(values.min()), float(values.max())
    return (low, high) if high > low else (low, low + 1.0)


def _bound(player: Learner, t: int) -> float:
    bound = player.regret_bound(t)
    return np.nan if bound is None else bound / t


def _rule(player: Learner) -> tuple:
    """What makes two learners' copies share a batch: the class and hyperparameters but the seed."""
    params = {k: v for k, v in player.get_params().items() if k != "seed"}
    return type(player), tuple(sorted((k, repr(v)) for k, v in params.items()))


class _Uniforms:
    """Each player's own stream of uniforms, drawn a block at a time."""

    def __init__(self, seeds: Sequence[np.random.SeedSequence]) -> None:
        self.generators = [np.random.default_rng(seed) for seed in seeds]
        self.block = np.empty((len(seeds), 0))
        self.at = 0

    def next(self) -> np.ndarray:
        if self.at == self.block.shape[1]:
            self.block = np.stack([g.random(_BLOCK) for g in self.generators])
            self.at = 0
        self.at += 1
        return self.block[:, self.at - 1]


def play_matches(
    matches: Sequence[Match],
    *,
    iterations: int,
    payoffs: str = "expected",
    log_every: int | None = None,
) -> list[SelfPlay]:
    """Play ``matches`` for ``iterations`` rounds each, all at once (see the module docstring).

    Args:
        matches: the matches.
        iterations: ``T``.
        payoffs: ``"expected"`` or ``"sampled"`` (see the module docstring).
        log_every: log every this many rounds, and the last (default: only the last).
    """
    if payoffs not in ("expected", "sampled"):
        raise ParameterError(f"payoffs must be 'expected' or 'sampled', not {payoffs!r}")
    if iterations < 1 or (log_every is not None and log_every < 1):
        raise ParameterError("iterations and log_every must be positive")
    if not matches:
        return []
    log_every = log_every or iterations
    k = len(matches)
    players, sizes, seeds, ranges = [], [], [], []
    for match in matches:
        m, n = match.game.shape
        driver_seed, nature_seed = match.seed.spawn(2)
        for player, size, seed, values in (
            (match.driver, m, driver_seed, match.game.row_payoffs),
            (match.nature, n, nature_seed, match.game.col_payoffs),
        ):
            players.append(player)
            sizes.append(size)
            seeds.append(seed)
            ranges.append(_range(values))
            player.reset(size, payoff_range=ranges[-1], seed=seed)
    sizes = np.array(sizes)
    width = int(sizes.max())
    # each player's gains against its partner's play: gains[s] = stack[s] @ current[partner[s]]
    stack = np.zeros((2 * k, width, width))
    for index, match in enumerate(matches):
        m, n = match.game.shape
        (a_low, a_high), (b_low, b_high) = ranges[2 * index], ranges[2 * index + 1]
        stack[2 * index, :m, :n] = (match.game.row_payoffs - a_low) / (a_high - a_low)
        stack[2 * index + 1, :n, :m] = ((match.game.col_payoffs - b_low) / (b_high - b_low)).T
    partner = np.arange(2 * k) ^ 1
    groups: dict[tuple, list[int]] = {}
    for slot, player in enumerate(players):
        groups.setdefault(_rule(player), []).append(slot)
    batches = []
    for slots in groups.values():
        batch = Batch(players[slots[0]], sizes[slots], np.random.default_rng(0))
        batches.append(
            (batch, np.array(slots), batch.current.shape[1], players[slots[0]].feedback == "bandit")
        )
    bandit = any(b[3] for b in batches)
    draws = payoffs == "sampled" or bandit
    uniforms = _Uniforms(seeds) if draws else None
    # one batch holding every player in slot order: its strategies are the round's, in place
    whole = len(batches) == 1 and batches[0][2] == width
    current = batches[0][0].current if whole else np.zeros((2 * k, width))
    if not whole:
        for batch, slots, w, _ in batches:
            current[slots, :w] = batch.current
    product = np.zeros((2 * k, width, 1))
    gains = product[:, :, 0]
    history = np.zeros((iterations, 2 * k))  # each player's gain of the strategy it played
    keep_plain = not all(b[0]._plain for b in batches)
    plain_sum = np.zeros((2 * k, width))  # the strategies played, summed (when batches weight them)
    spans = np.array([high - low for low, high in ranges])
    lows = np.array([low for low, _ in ranges])
    valid = np.arange(width)[None, :] < sizes[:, None]
    slots_all = np.arange(2 * k)
    matmul, vecdot = np.matmul, np.vecdot
    records: list[list[tuple]] = [[] for _ in range(k)]
    strategy_rows: list[list[tuple]] = [[] for _ in range(k)]
    for t in range(1, iterations + 1):
        against = current[::-1] if k == 1 else current[partner]
        matmul(stack, against[:, :, None], out=product)
        vecdot(current, gains, out=history[t - 1])
        if keep_plain:
            plain_sum += current
        if draws:
            actions = choose(current, uniforms.next())
            learned = stack[slots_all, :, actions[partner]] if payoffs == "sampled" else gains
        else:
            learned = gains
        if whole and not bandit:
            batches[0][0].learn(learned)
        else:
            for batch, slots, w, is_bandit in batches:
                if is_bandit:
                    own = stack[slots, actions[slots], actions[partner[slots]]]
                    batch.learn(own, actions=actions[slots])
                else:
                    batch.learn(learned[slots, :w])
                if not whole:
                    current[slots, :w] = batch.current
        if t % log_every == 0 or t == iterations:
            averages = np.zeros((2 * k, width))
            for batch, slots, w, _ in batches:
                averages[slots, :w] = batch.average()
            summed = plain_sum if keep_plain else _strategy_sums(batches, 2 * k, width)
            totals = matmul(stack, summed[partner][:, :, None])[:, :, 0]
            best = np.where(valid, totals, -np.inf).max(axis=1)
            regrets = (best - history[:t].sum(axis=0)) * spans / t
            for index, match in enumerate(matches):
                m, n = match.game.shape
                x_bar, y_bar = averages[2 * index, :m], averages[2 * index + 1, :n]
                x, y = current[2 * index, :m], current[2 * index + 1, :n]
                conv = nash_conv(match.game, x_bar, y_bar).nash_conv
                records[index].append(
                    (
                        t,
                        float(x @ match.game.row_payoffs @ y),
                        regrets[2 * index],
                        regrets[2 * index + 1],
                        _bound(match.driver, t),
                        _bound(match.nature, t),
                        conv,
                        conv / 2,
                    )
                )
                for player, names, now, average in (
                    ("driver", match.game.row_names, x, x_bar),
                    ("nature", match.game.col_names, y, y_bar),
                ):
                    strategy_rows[index].extend(
                        zip(
                            [t] * len(names),
                            [player] * len(names),
                            names,
                            now,
                            average,
                            strict=True,
                        )
                    )
    values = history[:, 0::2] * spans[0::2] + lows[0::2]  # x_t^T A y_t of every match
    results = []
    for index, match in enumerate(matches):
        log = pd.DataFrame(
            records[index],
            columns=[
                "t",
                "value",
                "driver_regret",
                "nature_regret",
                "driver_bound",
                "nature_bound",
                "nash_conv",
                "exploitability",
            ],
        )
        strategies = pd.DataFrame(
            strategy_rows[index], columns=["t", "player", "strategy", "current", "average"]
        )
        results.append(
            SelfPlay(
                match.game,
                match.driver,
                match.nature,
                log,
                strategies,
                float(values[:, index].mean()),
            )
        )
    return results


def _strategy_sums(batches: list, slots: int, width: int) -> np.ndarray:
    summed = np.zeros((slots, width))
    for batch, group, w, _ in batches:
        summed[group, :w] = batch.strategy_sum
    return summed


def self_play(
    game: MatrixGame,
    driver: str | Learner,
    nature: str | Learner,
    *,
    iterations: int = 1000,
    payoffs: str = "expected",
    seed: int | np.random.SeedSequence = 0,
    log_every: int = 1,
) -> SelfPlay:
    """Play ``iterations`` rounds of ``driver`` (rows) against ``nature`` (columns).

    Args:
        game: the matrix game.
        driver: the row player's learner, or its name.
        nature: the column player's learner, or its name.
        iterations: ``T``.
        payoffs: ``"expected"`` or ``"sampled"`` (see the module docstring).
        seed: seeds the players (``SeedSequence(seed).spawn(2)``: driver, nature).
        log_every: log every this many rounds (and the last).
    """
    row = make_learner(driver) if isinstance(driver, str) else driver
    col = make_learner(nature) if isinstance(nature, str) else nature
    if row is col:
        raise ParameterError("give the two players two learner objects")
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    match = Match(game, row, col, seq)
    return play_matches([match], iterations=iterations, payoffs=payoffs, log_every=log_every)[0]
