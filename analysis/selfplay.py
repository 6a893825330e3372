"""Self-play of a driver learner against a nature learner on a matrix game, logged as tidy frames.

Each round ``t`` both learners play their strategies ``x_t`` and ``y_t`` (and
draw actions ``a_t``, ``b_t`` from them). With ``payoffs="expected"`` a
full-information learner is told its payoff vector against the opponent's
mixed strategy (``A y_t`` for the row player, ``B^T x_t`` for the column
player); with ``payoffs="sampled"``, against the opponent's drawn action
(``A[:, b_t]``, ``B[a_t, :]``). A bandit learner only ever learns the payoff
of its own drawn action against the opponent's (``A[a_t, b_t]``).

The log records, per round: the value ``x_t^T A y_t``; each player's average
external regret ``(max_i sum_s u_s(i) - sum_s u_s . p_s) / t`` in the expected
payoffs; each learner's theoretical bound on it (``regret_bound / t``, NaN
where none is known); and the NashConv and exploitability of the average
strategies (:mod:`analysis.equilibrium`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from agents import Learner
from agents import learner as make_learner
from agents.base import Batch
from analysis.equilibrium import nash_conv
from nature_game.errors import ParameterError
from nature_game.metagame import MatrixGame

__all__ = ["SelfPlay", "self_play"]


@dataclass
class SelfPlay:
    """The result of :func:`self_play`.

    Attributes:
        game: the game played.
        driver: the row player's learner (its hyperparameters; the play ran on copies).
        nature: the column player's learner.
        log: one row per logged round: ``t``, ``value``, ``driver_regret``,
            ``nature_regret``, ``driver_bound``, ``nature_bound``, ``nash_conv``,
            ``exploitability``.
        strategies: one row per logged round, player and strategy: ``t``,
            ``player``, ``strategy``, ``current``, ``average``.
    """

    game: MatrixGame
    driver: Learner
    nature: Learner
    log: pd.DataFrame
    strategies: pd.DataFrame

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
        frame = self.strategies[
            (self.strategies.player == player) & (self.strategies.t == self.strategies.t.max())
        ]
        return frame[which].to_numpy()


def _range(values: np.ndarray) -> tuple[float, float]:
    low, high = float(values.min()), float(values.max())
    return (low, high) if high > low else (low, low + 1.0)


def _bound(player: Learner, t: int) -> float:
    bound = player.regret_bound(t)
    return np.nan if bound is None else bound / t


def _same_rule(a: Learner, b: Learner) -> bool:
    return type(a) is type(b) and {k: v for k, v in a.get_params().items() if k != "seed"} == {
        k: v for k, v in b.get_params().items() if k != "seed"
    }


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

    The learners' rules run as :class:`agents.base.Batch` copies (both players
    in one batch when they are the same learner), on the game's payoffs scaled
    once to each player's ``[0, 1]``.

    Args:
        game: the matrix game.
        driver: the row player's learner, or its name.
        nature: the column player's learner, or its name.
        iterations: ``T``.
        payoffs: ``"expected"`` or ``"sampled"`` (see the module docstring).
        seed: seeds the players' draws (``SeedSequence(seed).spawn(2)``).
        log_every: log every this many rounds (and the last).
    """
    if payoffs not in ("expected", "sampled"):
        raise ParameterError(f"payoffs must be 'expected' or 'sampled', not {payoffs!r}")
    if iterations < 1 or log_every < 1:
        raise ParameterError("iterations and log_every must be positive")
    m, n = game.shape
    row = make_learner(driver) if isinstance(driver, str) else driver
    col = make_learner(nature) if isinstance(nature, str) else nature
    (a_low, a_high), (b_low, b_high) = _range(game.row_payoffs), _range(game.col_payoffs)
    # the learners' own copies, reset as a user would, for their regret bounds
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    row_seed, col_seed = seq.spawn(2)
    row.reset(m, payoff_range=(a_low, a_high), seed=row_seed)
    col.reset(n, payoff_range=(b_low, b_high), seed=col_seed)
    a = (game.row_payoffs - a_low) / (a_high - a_low)  # the row player's gains
    bt = ((game.col_payoffs - b_low) / (b_high - b_low)).T  # the column player's, (n, m)
    width = max(m, n)
    # gains of both players in one product: [a @ y, bt @ x] = payoff_stack @ current[::-1]
    payoff_stack = np.zeros((2, width, width))
    payoff_stack[0, :m, :n] = a
    payoff_stack[1, :n, :m] = bt
    bandit = np.array([row.feedback == "bandit", col.feedback == "bandit"])
    draws = payoffs == "sampled" or bool(bandit.any())
    if _same_rule(row, col):
        groups = [(Batch(row, [m, n], np.random.default_rng(row_seed)), slice(0, 2))]
    else:
        groups = [
            (Batch(row, [m], np.random.default_rng(row_seed)), slice(0, 1)),
            (Batch(col, [n], np.random.default_rng(col_seed)), slice(1, 2)),
        ]
    current = np.zeros((2, width))
    for batch, rows in groups:
        current[rows, : batch.current.shape[1]] = batch.current
    product = np.zeros((2, width, 1))
    gains = product[:, :, 0]  # a view: the product is written in place each round
    history = np.zeros((iterations, 2))  # the gains of the strategies played, per round
    plain_sum = np.zeros((2, width))  # sum of the strategies played (their total gains: P @ sum)
    spans = np.array([a_high - a_low, b_high - b_low])
    records, strategy_rows = [], []
    fast = len(groups) == 1 and not draws  # one batch, expected payoffs: the common case
    # the strategies' plain sum: the batch's own when it averages plainly, else kept here
    keep_plain = not (fast and groups[0][0]._plain)
    matmul, vecdot = np.matmul, np.vecdot
    for t in range(1, iterations + 1):
        if fast:
            # the same buffers every round: the batch updates its strategies in place
            current = groups[0][0].current
            matmul(payoff_stack, current[::-1, :, None], out=product)
            vecdot(current, gains, out=history[t - 1])
            if keep_plain:
                plain_sum += current
            groups[0][0].learn(gains)
        else:
            if draws:
                chosen = np.concatenate([batch.draw() for batch, _ in groups])
                i, j = int(chosen[0]), int(chosen[1])
            matmul(payoff_stack, current[::-1, :, None], out=product)
            vecdot(current, gains, out=history[t - 1])
            plain_sum += current
            learned = gains
            if payoffs == "sampled":
                learned = np.zeros((2, width))
                learned[0, :m], learned[1, :n] = a[:, j], bt[:, i]
            current = current.copy()
            for batch, rows in groups:
                size = batch.current.shape[1]
                if bandit[rows].any():
                    own = np.array([a[i, j], bt[j, i]])[rows]
                    batch.learn(own, actions=chosen[rows])
                else:
                    batch.learn(learned[rows, :size])
                current[rows, :size] = batch.current
        if t % log_every == 0 or t == iterations:
            x, y = current[0, :m], current[1, :n]
            averages = _averages(groups, m, n)
            conv = nash_conv(game, averages[0], averages[1]).nash_conv
            played = plain_sum if keep_plain else groups[0][0].strategy_sum
            totals = np.matmul(payoff_stack, played[::-1, :, None])[:, :, 0]
            regrets = (totals.max(axis=1) - history[:t].sum(axis=0)) * spans / t
            records.append(
                (
                    t,
                    float(x @ game.row_payoffs @ y),
                    regrets[0],
                    regrets[1],
                    _bound(row, t),
                    _bound(col, t),
                    conv,
                    conv / 2,
                )
            )
            for player, names, now, average in (
                ("driver", game.row_names, x, averages[0]),
                ("nature", game.col_names, y, averages[1]),
            ):
                strategy_rows.extend(
                    zip([t] * len(names), [player] * len(names), names, now, average, strict=True)
                )
    log = pd.DataFrame(
        records,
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
        strategy_rows, columns=["t", "player", "strategy", "current", "average"]
    )
    return SelfPlay(game, row, col, log, strategies)


def _averages(batches: list, m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    if len(batches) == 1:
        average = batches[0][0].average()
        return average[0, :m], average[1, :n]
    return batches[0][0].average()[0, :m], batches[1][0].average()[0, :n]
