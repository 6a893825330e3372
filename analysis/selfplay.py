"""Repeated play of a driver learner against a nature learner on matrix games, as tidy frames.

Each round ``t`` both learners play their strategies ``x_t`` and ``y_t`` (and
draw actions ``a_t``, ``b_t`` from them) on the round's game ``A_t`` (the
match's matrix game every round, or, for play in the environment, the payoffs
of that round's own episodes). With ``payoffs="expected"`` a full-information
learner is told its payoff vector against the opponent's mixed strategy
(``A_t y_t`` for the row player, ``B_t^T x_t`` for the column player); with
``payoffs="sampled"``, against the opponent's drawn action (``A_t[:, b_t]``,
``B_t[a_t, :]``). A bandit learner only ever learns the payoff of its own drawn
action against the opponent's (``A_t[a_t, b_t]``).

The log records, per logged round: the value ``x_t^T A_t y_t``; each player's
average external regret ``(max_i sum_s u_s(i) - sum_s u_s . p_s) / t``, with
``u_s`` its payoff vector against the opponent's mixed strategy in round ``s``
(Cesa-Bianchi & Lugosi 2006, section 4.1); each learner's theoretical bound on
it (``regret_bound / t``, NaN where none is known); and the NashConv and
exploitability of the average strategies in the match's game
(:mod:`analysis.equilibrium`; OpenSpiel's definition).

:func:`play_matches` plays many matches at once: the copies of one learner's
rule (across all matches, as driver or as nature) run as one
:class:`agents.base.Batch`, the payoffs of all matches in one stacked product.
Each player draws from its own random stream (seeded from its match's seed),
so a match's results do not depend on which matches it is played with (up to
floating-point rounding where games of different shapes share a stack):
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
from nature_game.errors import ParameterError
from nature_game.metagame import MatrixGame
from nature_game.seeding import as_seed_sequence, children

__all__ = ["PAYOFFS", "Match", "Played", "SelfPlay", "play_matches", "self_play"]

#: The two kinds of full-information feedback (see the module docstring).
PAYOFFS = ("expected", "sampled")
PLAYERS = ("driver", "nature")
_BLOCK = 256  # uniforms drawn at a time for each player


@dataclass(frozen=True, eq=False)
class Match:
    """One repeated game: ``driver`` (rows) against ``nature`` (columns) on ``game``.

    Attributes:
        game: the matrix game (its NashConv is measured in it).
        driver: the row player's learner (reset here; its rule is played by copies).
        nature: the column player's learner.
        seed: seeds both players (its first two children: driver, nature;
            :func:`nature_game.seeding.children`, so the same seed plays the same match).
        rounds: optional, float ``(T', m, n)`` with ``T' >= T``: the driver's payoff
            in each round of a zero-sum game (nature's is its negative), in place of
            ``game``'s every round; ``game`` is then their expectation.
    """

    game: MatrixGame
    driver: Learner
    nature: Learner
    seed: np.random.SeedSequence
    rounds: np.ndarray | None = None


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
        mean_value: the driver's mean payoff ``x_t^T A_t y_t`` over all rounds.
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
            for player in PLAYERS
        ]
        return pd.concat(frames, ignore_index=True)

    def final(self, player: str, which: str = "average") -> np.ndarray:
        """A player's final ``"average"`` or ``"current"`` strategy."""
        last = self.strategies["t"] == self.strategies["t"].max()
        return self.strategies[last & (self.strategies["player"] == player)][which].to_numpy()


@dataclass(frozen=True, eq=False)
class Played:
    """What :func:`play_matches` measured, as arrays over logged rounds ``L`` and matches ``K``.

    Attributes:
        matches: the matches.
        t: the logged rounds, int ``(L,)``.
        value: ``x_t^T A_t y_t`` at the logged rounds, ``(L, K)``.
        regret: each player's average external regret, ``(L, K, 2)`` (driver, nature).
        nash_conv: of the average strategies, ``(L, K)``.
        current: the strategies played at the logged rounds, ``(L, K, 2, W)``
            (zero beyond a player's strategies).
        average: the average strategies, ``(L, K, 2, W)``.
        mean_value: each player's mean payoff over all rounds, ``(K, 2)`` (driver, nature).
    """

    matches: tuple[Match, ...]
    t: np.ndarray
    value: np.ndarray
    regret: np.ndarray
    nash_conv: np.ndarray
    current: np.ndarray
    average: np.ndarray
    mean_value: np.ndarray

    def log_frame(self) -> pd.DataFrame:
        """Every match's log: ``match`` (its index), ``t``, ``value``, the regrets, NashConv."""
        count, k = self.value.shape
        return pd.DataFrame(
            {
                "match": np.tile(np.arange(k), count),
                "t": np.repeat(self.t, k),
                "value": self.value.ravel(),
                "driver_regret": self.regret[:, :, 0].ravel(),
                "nature_regret": self.regret[:, :, 1].ravel(),
                "nash_conv": self.nash_conv.ravel(),
                "exploitability": self.nash_conv.ravel() / 2,
            }
        )

    def strategy_frame(self, matches: Sequence[int] | None = None) -> pd.DataFrame:
        """The strategies of ``matches`` (default all), one row per logged round and strategy.

        Columns: ``match``, ``t``, ``player``, ``strategy``, ``current``, ``average``.
        """
        frames = []
        count = len(self.t)
        for index in range(len(self.matches)) if matches is None else matches:
            game = self.matches[index].game
            for side, names in enumerate((game.row_names, game.col_names)):
                size = len(names)
                frames.append(
                    pd.DataFrame(
                        {
                            "match": index,
                            "t": np.repeat(self.t, size),
                            "player": PLAYERS[side],
                            "strategy": np.tile(np.asarray(names, dtype=object), count),
                            "current": self.current[:, index, side, :size].ravel(),
                            "average": self.average[:, index, side, :size].ravel(),
                        }
                    )
                )
        return pd.concat(frames, ignore_index=True)

    def result(self, index: int) -> SelfPlay:
        """Match ``index`` as a :class:`SelfPlay`, its learners' regret bounds included."""
        match = self.matches[index]
        log = self.log_frame()
        log = log[log["match"] == index].drop(columns="match").reset_index(drop=True)
        for player, who in zip(PLAYERS, (match.driver, match.nature), strict=True):
            log.insert(
                log.columns.get_loc("nash_conv"),
                f"{player}_bound",
                [_bound(who, int(t)) for t in self.t],
            )
        strategies = self.strategy_frame([index]).drop(columns="match")
        return SelfPlay(
            match.game,
            match.driver,
            match.nature,
            log,
            strategies,
            float(self.mean_value[index, 0]),
        )


def _bound(player: Learner, t: int) -> float:
    bound = player.regret_bound(t)
    return np.nan if bound is None else bound / t


def _rule(player: Learner) -> tuple:
    """What lets two learners' copies share a batch: the class and hyperparameters but the seed."""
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


def _payoff_range(match: Match, iterations: int) -> tuple[tuple[float, float], ...]:
    """Each player's payoff range (a constant game's range is widened to length 1)."""

    def spread(values: np.ndarray) -> tuple[float, float]:
        low, high = float(values.min()), float(values.max())
        return (low, high) if high > low else (low, low + 1.0)

    if match.rounds is None:
        return spread(match.game.row_payoffs), spread(match.game.col_payoffs)
    rounds = match.rounds
    if not match.game.is_zero_sum:
        raise ParameterError("a match with per-round payoffs needs a zero-sum game")
    if rounds.ndim != 3 or rounds.shape[0] < iterations or rounds.shape[1:] != match.game.shape:
        raise ParameterError(
            f"rounds must have shape (T >= {iterations}, {match.game.shape[0]}, "
            f"{match.game.shape[1]}), not {rounds.shape}"
        )
    if not np.isfinite(rounds[:iterations]).all():
        raise ParameterError("the per-round payoffs hold NaN or infinity")
    low, high = spread(rounds[:iterations])
    return (low, high), (-high, -low)


def _groups(players: Sequence[Learner]) -> list[list[int]]:
    """The slots of the players whose copies share a batch, in first-seen order."""
    groups: dict[tuple, list[int]] = {}
    for slot, player in enumerate(players):
        groups.setdefault(_rule(player), []).append(slot)
    return list(groups.values())


def play_matches(
    matches: Sequence[Match],
    *,
    iterations: int,
    payoffs: str = "expected",
    log_every: int | None = None,
) -> Played:
    """Play ``matches`` for ``iterations`` rounds each, all at once (see the module docstring).

    Players are laid out in slots (``2 k`` the driver of match ``k``, ``2 k + 1``
    its nature), reordered so each batch's copies are contiguous: a batch's
    strategies are a view into the array of everyone's, updated in place.

    Args:
        matches: the matches.
        iterations: ``T``.
        payoffs: ``"expected"`` or ``"sampled"`` (see the module docstring).
        log_every: log every this many rounds, and the last (default: only the last).
    """
    if payoffs not in PAYOFFS:
        raise ParameterError(f"payoffs must be 'expected' or 'sampled', not {payoffs!r}")
    if iterations < 1 or (log_every is not None and log_every < 1):
        raise ParameterError("iterations and log_every must be positive")
    if not matches:
        raise ParameterError("give at least one match")
    matches = tuple(matches)
    log_every = log_every or iterations
    k = len(matches)
    players, sizes, seeds, ranges, seen = [], [], [], [], set()
    for match in matches:
        driver_seed, nature_seed = children(match.seed, 2)
        for player, size, seed, span in zip(
            (match.driver, match.nature),
            match.game.shape,
            (driver_seed, nature_seed),
            _payoff_range(match, iterations),
            strict=True,
        ):
            if id(player) in seen:
                raise ParameterError(f"{player!r} plays twice: give every player its own object")
            seen.add(id(player))
            players.append(player)
            sizes.append(size)
            seeds.append(seed)
            ranges.append(span)
            player.reset(size, payoff_range=span, seed=seed)
    groups = _groups(players)
    slot_of = np.concatenate([np.array(g) for g in groups])  # internal position -> slot
    where = np.argsort(slot_of)  # slot -> internal position
    partner = where[slot_of ^ 1]
    count = 2 * k
    sizes_int = np.array(sizes)[slot_of]
    width = int(sizes_int.max())
    lows = np.array([ranges[s][0] for s in slot_of])
    spans = np.array([ranges[s][1] - ranges[s][0] for s in slot_of])
    # raw[i]: player i's payoffs, (own strategies, partner's); stack[i]: scaled to [0, 1]
    raw = np.zeros((count, width, width))
    for index, match in enumerate(matches):
        m, n = match.game.shape
        raw[where[2 * index], :m, :n] = match.game.row_payoffs
        raw[where[2 * index + 1], :n, :m] = match.game.col_payoffs.T
    valid = np.arange(width)[None, :] < sizes_int[:, None]
    stack = np.where(
        valid[:, :, None] & valid[partner][:, None, :],
        (raw - lows[:, None, None]) / spans[:, None, None],
        0.0,
    )
    worlds = _worlds(matches, where, lows, spans, iterations)
    current = np.zeros((count, width))
    batches, at = [], 0
    for group in groups:
        rows = slice(at, at + len(group))
        w = int(sizes_int[rows].max())
        batch = Batch(players[group[0]], sizes_int[rows], out=current[rows, :w])
        batches.append((batch, rows, w, players[group[0]].feedback == "bandit"))
        at += len(group)
    bandit = any(b[3] for b in batches)
    uniforms = _Uniforms([seeds[s] for s in slot_of]) if payoffs == "sampled" or bandit else None
    product = np.zeros((count, width, 1))
    gains = product[:, :, 0]  # a view: each round's product is written in place
    # what each player plays against: a view of the strategies for one match, else gathered
    single = k == 1
    against = current[::-1] if single else np.zeros((count, width))
    against_3d = against[:, :, None]
    # full information on expected payoffs: each batch learns from a fixed view of the gains
    feeds = [(batch.learn, gains[rows, :w]) for batch, rows, w, _ in batches]
    # every pure strategy's gains summed over the rounds; when the game is the same every
    # round and the batches average plainly, they come from the batches' strategy sums
    derived = not worlds and all(b[0]._plain for b in batches)
    gain_sum = np.zeros((count, width))
    block = np.zeros((min(iterations, 1024), count))  # the gains of the strategies played
    block_size = len(block)
    played_sum, filled = np.zeros(count), 0
    everyone = np.arange(count)
    drivers = where[0::2]
    at_log = where.reshape(k, 2)
    logged = [t for t in range(1, iterations + 1) if t % log_every == 0 or t == iterations]
    shape = (len(logged), k)
    value, conv, regret = np.zeros(shape), np.zeros(shape), np.zeros((*shape, 2))
    current_log, average_log = np.zeros((*shape, 2, width)), np.zeros((*shape, 2, width))
    matmul, vecdot, take = np.matmul, np.vecdot, np.take
    line, next_log, row = 0, logged[0], 0
    for t in range(1, iterations + 1):
        for rows, cols, m, n, scaled_rows, scaled_cols in worlds:
            stack[rows, :m, :n] = scaled_rows[t - 1]
            stack[cols, :n, :m] = scaled_cols[t - 1]
        if not single:
            take(current, partner, axis=0, out=against)
        matmul(stack, against_3d, out=product)
        vecdot(current, gains, out=block[row])
        if not derived:
            gain_sum += gains
        if uniforms is None:
            for learn, feed in feeds:
                learn(feed)
        else:
            actions = choose(current, uniforms.next())
            learned = stack[everyone, :, actions[partner]] if payoffs == "sampled" else gains
            for batch, rows, w, is_bandit in batches:
                if is_bandit:
                    own = stack[everyone[rows], actions[rows], actions[partner[rows]]]
                    batch.learn(own, actions=actions[rows])
                else:
                    batch.learn(learned[rows, :w])
        row += 1
        if t == next_log or row == block_size:
            played_sum += block[filled:row].sum(axis=0)
            filled = row
            if row == block_size:
                row = filled = 0
        if t == next_log:
            averages = np.zeros((count, width))
            for batch, rows, w, _ in batches:
                averages[rows, :w] = batch.average()
            if derived:
                sums = np.zeros((count, width))
                for batch, rows, w, _ in batches:
                    sums[rows, :w] = batch.strategy_sum
                gain_sum = matmul(stack, sums[partner][:, :, None])[:, :, 0]
            best = np.where(valid, gain_sum, -np.inf).max(axis=1)
            regret[line] = ((best - played_sum) * spans / t)[at_log]
            value[line] = (block[row - 1] * spans + lows)[drivers]
            conv[line] = _nash_conv(raw, averages, partner, valid)[at_log].sum(axis=1)
            current_log[line] = current[at_log]
            average_log[line] = averages[at_log]
            line += 1
            next_log = logged[min(line, len(logged) - 1)]
    mean_value = (played_sum / iterations * spans + lows)[at_log]
    return Played(
        matches, np.array(logged), value, regret, conv, current_log, average_log, mean_value
    )


def _nash_conv(
    raw: np.ndarray, strategies: np.ndarray, partner: np.ndarray, valid: np.ndarray
) -> np.ndarray:
    """Each player's gain from deviating to a best response (a match's sum is its NashConv)."""
    against = np.matmul(raw, strategies[partner][:, :, None])[:, :, 0]
    best = np.where(valid, against, -np.inf).max(axis=1)
    return best - np.vecdot(strategies, against)


def _worlds(
    matches: Sequence[Match],
    where: np.ndarray,
    lows: np.ndarray,
    spans: np.ndarray,
    iterations: int,
) -> list[tuple]:
    """The per-round games of the matches that have them, scaled, one entry per distinct one."""
    found: dict[int, tuple] = {}
    for index, match in enumerate(matches):
        if match.rounds is None:
            continue
        row, col = where[2 * index], where[2 * index + 1]
        entry = found.get(id(match.rounds))
        if entry is None:
            rounds = match.rounds[:iterations]
            scaled_rows = (rounds - lows[row]) / spans[row]
            scaled_cols = np.swapaxes((-rounds - lows[col]) / spans[col], 1, 2)
            entry = found[id(match.rounds)] = ([], [], *match.game.shape, scaled_rows, scaled_cols)
        entry[0].append(row)
        entry[1].append(col)
    return [(np.array(rows), np.array(cols), *rest) for rows, cols, *rest in found.values()]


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
    match = Match(game, row, col, as_seed_sequence(seed))
    played = play_matches([match], iterations=iterations, payoffs=payoffs, log_every=log_every)
    return played.result(0)
