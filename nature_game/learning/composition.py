"""Composite strategies: the paper's Algorithm 2, region by region, and the composite policy.

Rosman & Ramamoorthy's Strategy Composition Algorithm (section II.B), for one
region of a new road, with primitives ``Psi = {psi_1 .. psi_N}``::

    beta <- (1 + sqrt(2 ln N / T))^-1
    w(1)(i) <- 1 / N
    for t = 1..T:
        psi~ = w(t) . Psi
        G(psi_i, psi~, Q) <- ((E[R(psi~, Q)] - E[R(psi_i, Q)]) + 1) / 2
        W(t)(i) <- w(t)(i) beta^G(psi_i, psi~, Q)
        w(t+1)(i) <- W(t)(i) / sum_j W(t)(j)
    return psi~ = w(T+1) . Psi

``E[R(P, Q)]`` is the expected per-step reward of policy ``P`` against
nature's policy ``Q``, the rewards scaled to ``[0, 1]`` so that ``G`` lies in
``[0, 1]``. Each iteration estimates it afresh, in ``games`` games of every
primitive against ``Q``, by default the paper's nature (a uniformly random
built-in car strategy at every step). ``psi~`` plays primitive ``i`` with
probability ``w(i)``, so ``E[R(psi~, Q)] = sum_i w(i) E[R(psi_i, Q)]``.

Where a region's games are played (:data:`CONTEXTS`):

* ``"in-context"`` (the default): the region where it lies on the road. The
  regions are composed in order; a game drives the road from its start (row 0,
  a uniform lane, no cars) with the composite of the regions before, already
  composed (their final weights, in the composite's mode), then follows the
  primitive through the region's ``L`` rows, and is paid for those rows only. So
  the driver arrives in the lane and among the cars that the road before leaves
  it, and the rows run on into the next region (the driver on the region's last
  row sees the next region's rows, not its own first ones). ``games * steps``
  paid steps per primitive and iteration, as in isolation: ``games * ceil(steps
  / L)`` passes through the region (:func:`region_passes`). The first region is
  entered from the road's start, on every lap alike. Where nature is Markov (the
  built-in natures are), the road before a region is driven once per pass and the
  ``N`` primitives' games start the region from where it left the driver
  (:func:`_arrivals`: the same distribution, ``N`` times fewer steps before the region,
  and common random numbers across the primitives); a nature with a memory of the game,
  or one that answers its driver (each primitive's games against its own answer, bound to
  the whole road: :func:`sample_payoffs`), drives the road before in each primitive's game.
* ``"isolated"``: the region as a road of its own, which repeats
  (:func:`region_rules`), driven for ``steps`` steps in each game. A region whose
  top row does not join its bottom row (``MEANDER_L``, ``R7``...) then forces
  deviations the road does not have.

The weights are a learner of :mod:`agents` (by default ``mw``, the paper's
multiplicative weights), whose payoff for primitive ``i`` is its advantage over
the composite, ``E[R(psi_i, Q)] - E[R(psi~, Q)]`` in ``[-1, 1]``: ``mw``'s loss
``1 - g(i)`` is then exactly ``G(psi_i, psi~, Q)``. Nature may learn too: given
a nature learner, it mixes a set of pure strategies (by default the paper's
three car strategies), each iteration's payoffs are a matrix ``A(t)[i, j]``,
and nature's payoff for strategy ``j`` is ``1 - (w . A(t))_j``. Any driver
learner plays against any nature learner this way.

The composite policy drives a whole road in one of two modes:

* ``"switch"`` (the default): at each region's entry, draw a primitive from that
  region's weights and follow it through the region;
* ``"mixture"``: the paper's state-weighted action mixture,
  ``p~_kj = sum_i w_i p^i_kj p^i_k`` normalised over the actions ``j``, where
  ``p^i_kj`` is primitive ``i``'s probability of action ``j`` in state ``k``
  and ``p^i_k`` its probability of being in state ``k`` on the region.

``p^i_k`` comes by default from the visit counts of the games that estimate the
payoffs (:func:`sample_payoffs`; in context, the visits of the region's rows). With
``occupancy="exact"`` (isolated regions only),
:func:`compose_road` computes it instead on the exact model of each region
(:mod:`nature_game.exact`; :func:`exact_occupancy`): the expected visits of each
state in a game of ``steps`` steps against nature; that needs a model of every
region (a stationary nature, terrain control off), and a region without one is
an error (:attr:`Composition.occupancy_from` records the source).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numba import njit

from agents import Learner, learn_from
from agents import learner as make_learner
from nature_game import exact
from nature_game.base.errors import ParameterError
from nature_game.base.seeding import children
from nature_game.game.road import Road
from nature_game.game.rules import Rules
from nature_game.policies.episodes import Episodes
from nature_game.policies.policy import DRIVER, NATURE, Policy, SeedLike, faces_its_driver, facing
from nature_game.policies.stacked import Assigned, AssignedTables, faced
from nature_game.policies.tabular import (
    KERNEL_DRIVERS,
    KernelRows,
    StateSpace,
    TabularPolicy,
    sample_table,
)

__all__ = [
    "CONTEXTS",
    "MODES",
    "CompositePolicy",
    "Composition",
    "Context",
    "Payoffs",
    "compose",
    "compose_road",
    "exact_occupancy",
    "mixture_table",
    "other_mode",
    "region_passes",
    "region_rules",
    "reward_scale",
    "sample_payoffs",
]

#: The composite policy's modes.
MODES = ("switch", "mixture")
#: Where :func:`compose_road` takes the mixture's state occupancies ``p^i_k`` from.
OCCUPANCIES = ("sampled", "exact")
#: Where :func:`compose_road` plays a region's games: where it lies on the road, or alone.
CONTEXTS = ("in-context", "isolated")


def reward_scale(rules: Rules) -> tuple[float, float]:
    """The lowest and highest per-step reward of the game, to scale rewards to ``[0, 1]``."""
    cells = (rules.paved_reward, rules.unpaved_reward)
    low = min(cells) + min(0.0, rules.collision_reward)
    high = max(cells) + max(0.0, rules.collision_reward)
    if high <= low:
        raise ParameterError("every step has the same reward: there is nothing to compose")
    return low, high


def region_rules(rules: Rules, index: int) -> Rules:
    """The game on region ``index`` of ``rules.road``, as a road of its own (which repeats).

    The same rules otherwise, nature's terrain control included.
    """
    region = rules.road.region(index)
    return Rules(
        Road(region.navigability, rules.road.region_length),
        terrain_control=rules.terrain_control,
        horizon=rules.horizon,
        max_spawn=rules.max_spawn,
        paved_reward=rules.paved_reward,
        unpaved_reward=rules.unpaved_reward,
        collision_reward=rules.collision_reward,
    )


def other_mode(mode: str) -> str:
    """The composite's mode that is not ``mode`` (the assessment drives both)."""
    if mode not in MODES:
        raise ParameterError(f"mode must be one of {MODES}, not {mode!r}")
    return MODES[1 - MODES.index(mode)]


def region_passes(region_length: int, *, games: int, steps: int) -> int:
    """Passes through a region in context with the paid steps of ``games`` games of ``steps``.

    ``games * ceil(steps / L)``: a pass is paid for the region's ``L`` rows.
    """
    if games < 1 or steps < 1:
        raise ParameterError(f"games and steps must be positive, not {games} and {steps}")
    return games * -(-steps // region_length)


@dataclass(frozen=True)
class Context:
    """Where a region lies on the road, and how the road before it is driven.

    Attributes:
        region: the region's index on the road.
        weights: the final weights of the regions before it, float ``(region, N)``.
        mode: the composite's mode on those regions (:data:`MODES`).
        occupancy: for ``"mixture"``, their state visits per primitive, float
            ``(region, N, n_states)``; else ``None``.
    """

    region: int
    weights: np.ndarray
    mode: str = "switch"
    occupancy: np.ndarray | None = None


def _stack(primitives: Sequence[TabularPolicy]) -> np.ndarray:
    spaces = {p.space for p in primitives}
    if len(spaces) != 1:
        raise ParameterError("the primitives must share one state space")
    return np.stack([p.table for p in primitives])


@dataclass(frozen=True)
class Payoffs:
    """Sampled payoffs of the primitives on one region.

    Attributes:
        rewards: ``E[R(psi_i, Q)]`` estimated afresh at each iteration, float ``(T, N)``.
        occupancy: how often each primitive was in each state, float ``(N, n_states)``.
    """

    rewards: np.ndarray
    occupancy: np.ndarray


def sample_payoffs(
    primitives: Sequence[TabularPolicy],
    rules: Rules,
    nature: Policy | Sequence[Policy],
    *,
    iterations: int,
    games: int,
    steps: int,
    seed: np.random.SeedSequence,
    tables: np.ndarray | None = None,
    visits: np.ndarray | None = None,
    context: Context | None = None,
) -> Payoffs:
    """Estimate every primitive's scaled per-step reward on a region, once per iteration.

    All ``iterations * N * M * games`` games are played at once on the batched
    engine: nature's policies do not depend on the weights, so the estimates of
    every iteration can be drawn before the weights are updated.

    Args:
        primitives: the ``N`` primitives.
        rules: the game on the region alone, or, with a ``context``, on the whole road.
        nature: nature's policy, or ``M`` policies (its pure strategies).
        iterations: ``T``.
        games: games per primitive (and nature strategy) per iteration.
        steps: paid steps per game (with a ``context``, the region's length ``L``).
        seed: seeds the games.
        tables: the primitives' tables stacked, float ``(N, n_states, 3)``, if the caller
            has them already (:func:`compose_road` stacks them once for every region).
        visits: where to count the visits, float ``(N, n_states)`` of zeros (the
            payoffs' ``occupancy`` is then this array); a fresh array by default.
        context: where the region lies on ``rules.road`` (module docstring, "in
            context"): the regions before it are first driven with their composite,
            unpaid and uncounted (once per pass, the primitives' games forked from its
            end, when nature is Markov: :func:`_arrivals`; else in every game);
            ``None``: ``rules`` is the region's own.

    Returns:
        rewards ``(T, N)`` for one nature policy, ``(T, N, M)`` for several.

    A nature that answers its driver (:meth:`~nature_game.policies.policy.Policy.face`)
    plays each primitive's games as its answer to that primitive, bound to ``rules``: on a
    region isolated, the region's road; in context, the whole road, where it answers the
    primitive as if it drove the whole road. On the rows before the region, where the
    composite drives, it plays that same policy, and the game is paid for the region's rows
    only, so it is nature's best response to the game's primitive, not to the in-context
    driver (which in the ``switch`` mode has no action probabilities per state). Its games
    are not forked: the road before is driven against each primitive's own answer.
    """
    single = isinstance(nature, Policy)
    natures = [nature] if single else list(nature)
    if not natures or any(p.agent != NATURE for p in natures):
        raise ParameterError("nature must be a nature policy or a list of them")
    tables = _stack(primitives) if tables is None else tables
    space = primitives[0].space
    space.check(rules, what="the primitives")
    n, m = len(primitives), len(natures)
    total = iterations * n * m * games
    block = np.arange(total) // games  # (t * N + i) * M + j
    which = (block // m) % n
    lead = 0  # the steps before the region's rows: unpaid, uncounted
    arrivals = None
    answering = any(faces_its_driver(p) for p in natures)
    if context is None:
        driver = AssignedTables(tables, space, which)
    else:
        length = rules.road.region_length
        if steps != length:
            raise ParameterError(
                f"in context a game is paid for the region's {length} rows: steps must be "
                f"{length}, not {steps}"
            )
        if context.region and _forks(natures):
            arrival_seed, seed = children(seed, 2)
            arrivals = _arrivals(
                primitives, rules, context, natures, passes=iterations * games, seed=arrival_seed
            )
            driver = AssignedTables(tables, space, which)
        else:
            driver, lead = _InContext(primitives, rules, context, which), context.region * length
    if answering:  # each primitive's games against nature's answer to that primitive
        opponent = faced(natures, primitives, block % m, which)
    else:
        opponent = natures[0] if m == 1 else Assigned(natures, block % m)
    episodes = Episodes(rules, opponent, driver, games=total, seed=seed)
    if arrivals is not None:  # game ((t * N + i) * M + j) * games + q starts where game
        # ((t * games + q) * M + j) of the road before ends
        game = np.arange(total)
        fork = (game // (n * m * games) * games + game % games) * m + block % m
        episodes.engine.set_state(
            row=context.region * length, **{key: at[fork] for key, at in arrivals.items()}
        )
    low, high = reward_scale(rules)
    reward = np.zeros(total)
    if visits is None:
        visits = np.zeros((n, space.n_states))
    elif (
        visits.shape != (n, space.n_states)
        or visits.dtype != np.float64
        or not visits.flags.c_contiguous
    ):
        raise ParameterError(f"visits must be C-contiguous float ({n}, {space.n_states})")
    flat = visits.reshape(-1)
    for t, step in enumerate(episodes.play_states(lead + steps)):
        if t >= lead:  # the region's own rows
            _count(flat, driver.which, space.n_states, step.state)
            reward += step.reward
    scaled = (reward / steps - low) / (high - low)
    rewards = scaled.reshape(iterations, n, m, games).mean(axis=3)
    return Payoffs(rewards[:, :, 0] if single else rewards, visits)


def _forks(natures: Sequence[Policy]) -> bool:
    """Whether games may be forked where a region begins: when the state is the engine's.

    So when every nature policy is Markov (:attr:`Policy.markov`); the fork copies the
    engine's state, the terrain included under terrain control. Not when one answers its
    driver: each primitive's games then face a nature of their own, so the road before is
    not the same drive for every primitive.
    """
    return all(p.markov and not faces_its_driver(p) for p in natures)


def _arrivals(
    primitives: Sequence[TabularPolicy],
    rules: Rules,
    context: Context,
    natures: Sequence[Policy],
    *,
    passes: int,
    seed: np.random.SeedSequence,
) -> dict[str, np.ndarray]:
    """Where the road before ``context``'s region leaves the driver, ``passes`` times per strategy.

    Game ``p * M + j`` (pass ``p = t * games + q`` of iteration ``t``) drives the rows
    before the region with the composite of the regions before, against nature's
    policy ``j``. The ``N`` primitives' games of ``(t, j, q)`` all start the region from
    its end state: common random numbers, and ``N`` times fewer steps before the
    region than if each drove the road before on its own, with the same distribution
    (every policy is Markov: :func:`_forks`).

    Returns:
        each game's state as :meth:`~nature_game.game.engine.Engine.set_state` takes it:
        ``lane``, int ``(passes * M,)``, ``distance``, int ``(passes * M, W)``, and with
        terrain control ``navigability``, float ``(passes * M, L, W)``.
    """
    m = len(natures)
    weights, occupancy = _before(primitives, rules, context)
    composite = CompositePolicy(primitives, weights, mode=context.mode, occupancy=occupancy)
    opponent = natures[0] if m == 1 else Assigned(natures, np.arange(passes * m) % m)
    episodes = Episodes(rules, opponent, composite, games=passes * m, seed=seed)
    for _ in episodes.play_states(context.region * rules.road.region_length):
        pass
    engine = episodes.engine
    state = {"lane": engine.lane, "distance": engine.distance}
    if rules.terrain_control:
        state["navigability"] = engine.navigability
    return state


@njit(cache=True, nogil=True)
def _count(visits, which, n_states, state):
    """One visit of each game's state, ``visits[which * n_states + state] += 1`` (flat)."""
    for game in range(state.size):
        visits[which[game] * n_states + state[game]] += 1.0


def exact_occupancy(
    primitives: Sequence[TabularPolicy],
    rules: Rules,
    nature: Policy | Sequence[Policy],
    *,
    steps: int,
) -> np.ndarray:
    """The expected visits of each state by each primitive in a game of ``steps`` steps.

    What :func:`sample_payoffs` counts (per game, and summed over nature's
    strategies when there are several, which it plays equally often), computed
    on the exact model (:func:`nature_game.exact.evaluate`): from row 0, a
    uniform lane and no cars, against each nature policy (one that answers its driver,
    against its answer to each primitive).

    Returns:
        float ``(N, n_states)`` over the primitives' state space.

    Raises:
        ParameterError: where the model cannot be built (the model's own error).
    """
    single = isinstance(nature, Policy)
    natures = [nature] if single else list(nature)
    space = primitives[0].space
    space.check(rules, what="the primitives")
    out = np.zeros((len(primitives), space.n_states))
    for opponent in natures:
        shared = None if faces_its_driver(opponent) else exact.build_model(rules, opponent)
        index = None if shared is None else space.index(shared.observations())
        for i, primitive in enumerate(primitives):
            model = shared
            if shared is None:  # nature's answer to this primitive (Policy.face)
                model = exact.build_model(rules, facing(opponent, primitive))
                index = space.index(model.observations())
            visits = exact.evaluate(model, primitive, steps=steps).occupancy
            out[i] += np.bincount(index, weights=visits, minlength=space.n_states)
    return out


def _player(
    spec: str | Learner,
    n: int,
    rounds: int,
    seed: np.random.SeedSequence,
    *,
    full: tuple[float, float],
    bandit: tuple[float, float],
) -> Learner:
    """A fresh learner for ``n`` strategies, its payoffs in ``full`` or (bandit) ``bandit``."""
    if isinstance(spec, Learner):
        player = spec.clone()
    else:
        player = make_learner(spec, rounds=rounds) if spec == "mw" else make_learner(spec)
    return player.reset(n, payoff_range=full if player.feedback == "full" else bandit, seed=seed)


@dataclass(frozen=True)
class Run:
    """Algorithm 2 on one region.

    Attributes:
        weights: the driver's ``w(1) .. w(T+1)``, float ``(T + 1, N)``.
        values: the game's value ``E[R(psi~(t), Q(t))]``, float ``(T,)``.
        nature_weights: nature's strategies ``(T + 1, M)`` when it learns, else ``None``.
    """

    weights: np.ndarray
    values: np.ndarray
    nature_weights: np.ndarray | None = None

    @property
    def composite(self) -> np.ndarray:
        """The weights the composite plays, float ``(N,)``.

        Against a fixed nature (the paper's), Algorithm 2's ``return``: the last
        weights ``w(T+1)``, a best response to a stochastic opponent (not an
        equilibrium search). When nature learns too, the time average ``(1/T)
        sum_t w(t)``: in a zero-sum game the average strategies of two players with
        regrets ``R_1(T)``, ``R_2(T)`` are an equilibrium to within ``(R_1(T) +
        R_2(T)) / T`` (Freund & Schapire 1999, section 2.3), while the last iterates
        of multiplicative weights cycle round it and need not converge.
        """
        if self.nature_weights is None:
            return self.weights[-1]
        return self.weights[:-1].mean(axis=0)

    @property
    def nature_composite(self) -> np.ndarray | None:
        """Nature's time-average strategy ``(1/T) sum_t y(t)`` when it learns, else ``None``."""
        return None if self.nature_weights is None else self.nature_weights[:-1].mean(axis=0)


def compose(
    rewards: np.ndarray,
    *,
    driver: str | Learner = "mw",
    nature: str | Learner | None = None,
    seed: np.random.SeedSequence | None = None,
) -> Run:
    """Algorithm 2's weights, given each iteration's payoffs.

    Args:
        rewards: ``E[R(psi_i, Q)]`` at each iteration, scaled to ``[0, 1]``:
            float ``(T, N)`` against one nature policy, or ``(T, N, M)`` against
            ``M`` pure strategies of nature.
        driver: the driver's learner (``"mw"``, the paper's, by default).
        nature: nature's learner over its ``M`` strategies (``(T, N, M)`` only;
            ``None``: nature mixes them uniformly).
        seed: seeds the learners (those that draw).
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    if rewards.ndim == 2:
        if nature is not None:
            raise ParameterError(
                "a nature learner needs payoffs against several strategies (T, N, M)"
            )
        rewards = rewards[:, :, None]
    if rewards.ndim != 3 or rewards.size == 0:
        raise ParameterError(
            f"rewards must be a (T, N) or (T, N, M) array, not shape {rewards.shape}"
        )
    if rewards.min() < 0 or rewards.max() > 1:
        raise ParameterError("rewards must be scaled to [0, 1]")
    iterations, n, m = rewards.shape
    seeds = (seed or np.random.SeedSequence()).spawn(2)
    # a full-information driver learns each primitive's advantage over the composite;
    # a bandit one sees only the reward of the primitive it draws
    player = _player(driver, n, iterations, seeds[0], full=(-1.0, 1.0), bandit=(0.0, 1.0))
    opponent = _player(
        nature if nature is not None else "uniform",
        m,
        iterations,
        seeds[1],
        full=(0.0, 1.0),
        bandit=(0.0, 1.0),
    )
    weights = np.empty((iterations + 1, n))
    nature_weights = np.empty((iterations + 1, m))
    values = np.empty(iterations)
    for t in range(iterations):
        w = weights[t] = player.strategy()
        y = nature_weights[t] = opponent.strategy()
        reward = rewards[t] @ y  # E[R(psi_i, Q)] against nature's mix
        values[t] = w @ reward  # E[R(psi~, Q)]
        advantage = reward - values[t] if player.feedback == "full" else reward
        learn_from(player, advantage)  # mw: W(t)(i) = w(t)(i) beta^G(psi_i, psi~, Q)
        if nature is not None:  # the uniform mix of a nature that does not learn stays put
            learn_from(opponent, 1.0 - w @ rewards[t])
    weights[iterations] = player.strategy()
    nature_weights[iterations] = opponent.strategy()
    return Run(weights, values, nature_weights if nature is not None else None)


def mixture_table(tables: np.ndarray, weights: np.ndarray, occupancy: np.ndarray) -> np.ndarray:
    """The paper's action mixture ``p~_kj = sum_i w_i p^i_kj p^i_k``, normalised over ``j``.

    Args:
        tables: ``p^i_kj``, float ``(N, n_states, 3)``.
        weights: ``w``, float ``(N,)``.
        occupancy: visit counts (or probabilities) of each state under each
            primitive, float ``(N, n_states)``; normalised here to ``p^i_k``.

    Returns:
        float ``(n_states, 3)``. In a state no primitive visits, the mixture
        falls back to ``sum_i w_i p^i_kj``.
    """
    occupancy = np.asarray(occupancy, dtype=np.float64)
    totals = occupancy.sum(axis=1, keepdims=True)
    p_state = np.divide(occupancy, totals, out=np.zeros_like(occupancy), where=totals > 0)
    mass = np.einsum("i,ik,ikj->kj", weights, p_state, tables)
    plain = np.einsum("i,ikj->kj", weights, tables)
    norm = mass.sum(axis=1, keepdims=True)
    return np.where(norm > 0, mass / np.where(norm > 0, norm, 1), plain)


class CompositePolicy(Policy):
    """A driver that mixes primitives region by region (see the module docstring).

    Args:
        primitives: the primitives, in the order of the weights' columns.
        weights: each region's final weights, float ``(n_regions, N)``.
        mode: ``"switch"`` or ``"mixture"``.
        occupancy: for ``"mixture"``, each region's state visits per
            primitive, float ``(n_regions, N, n_states)``.
        names: the primitives' names (for display).
        seed: seeds the policy's generator.

    The composite needs to know which region it is in: it reads its row from
    the driver's ``info["row"]``, as the expert does.
    """

    agent = DRIVER

    def __init__(
        self,
        primitives: Sequence[TabularPolicy],
        weights: np.ndarray,
        *,
        mode: str = "switch",
        occupancy: np.ndarray | None = None,
        names: Sequence[str] | None = None,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(seed=seed)
        if mode not in MODES:
            raise ParameterError(f"mode must be one of {MODES}, not {mode!r}")
        self.tables = _stack(primitives)
        self.space: StateSpace = primitives[0].space
        self.weights = np.asarray(weights, dtype=np.float64)
        if self.weights.ndim != 2 or self.weights.shape[1] != len(primitives):
            raise ParameterError(
                f"weights must be (n_regions, {len(primitives)}), not {self.weights.shape}"
            )
        if not np.allclose(self.weights.sum(axis=1), 1) or self.weights.min() < 0:
            raise ParameterError("each region's weights must be a probability distribution")
        self.mode = mode
        self.names = (
            list(names) if names is not None else [f"psi_{i}" for i in range(len(primitives))]
        )
        if mode == "mixture":
            if occupancy is None or np.shape(occupancy) != (
                len(self.weights),
                len(primitives),
                self.space.n_states,
            ):
                raise ParameterError(
                    "the mixture mode needs each region's state occupancy per primitive, "
                    f"shape ({len(self.weights)}, {len(primitives)}, {self.space.n_states})"
                )
            self._mixtures = np.stack(
                [
                    mixture_table(self.tables, w, occ)
                    for w, occ in zip(self.weights, occupancy, strict=True)
                ]
            )
        self._current: np.ndarray | None = None

    def _bind(self, rules: Rules) -> None:
        self.space.check(rules, what="the composite policy's primitives")
        if rules.road.n_regions != len(self.weights):
            raise ParameterError(
                f"the composite was made for a road of {len(self.weights)} regions; this road "
                f"has {rules.road.n_regions}"
            )

    def reset(self, seed: SeedLike = None) -> CompositePolicy:
        """Restart the generator and forget the primitives being followed."""
        super().reset(seed)
        self._current = None
        return self

    def act_batch(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """Each game's action: from its region's primitive, or from the region's mixture."""
        if "row" not in info:
            raise ParameterError("the composite policy needs the driver's info, with the row")
        state = self.space.index(observation)
        tables, which = self._tables(np.asarray(info["row"], dtype=np.int64))
        return sample_table(tables, state, self.rng, which)

    def probabilities(self, observation: np.ndarray, info: Mapping[str, np.ndarray]) -> np.ndarray:
        """The mixture composite's action distribution per observation, float ``(B, 3)``.

        The :class:`~nature_game.policies.policy.DriverModel` protocol, so that the exact
        model evaluates the composite and answers it (``nature_game.exact``): in the
        ``mixture`` mode the action depends on the state and the region alone (the
        region from ``info["row"]``).

        Raises:
            ParameterError: in the ``switch`` mode, which has no such distribution: it
                draws a primitive as it enters a region and follows it, so what it does
                depends on that draw, not on the state alone.
        """
        if self.mode != "mixture":
            raise ParameterError(
                "the switch composite follows the primitive it drew on entering a region: "
                "its actions have no distribution per state (a best response to it would "
                "have to guess the draw); take the mixture composite (mode 'mixture')"
            )
        if "row" not in info:
            raise ParameterError("the composite policy needs the driver's info, with the row")
        state = self.space.index(np.atleast_2d(observation))
        region = np.asarray(info["row"], dtype=np.int64) // self.space.region_length
        return self._mixtures[region, state]

    def kernel_space(self) -> StateSpace:
        """The space the step kernel plays the composite in."""
        return self.space

    def kernel_draws(self, rows: np.ndarray) -> KernelRows:
        """The next steps' draws for the step kernel (a ``KernelRows``).

        Step by step, first the primitives chosen on entering a region, then each game's
        action uniform, as :meth:`act_batch` draws them.
        """
        which = np.empty(rows.shape, dtype=np.int64)
        u = np.empty(rows.shape)
        tables = self.tables
        for t, row in enumerate(np.asarray(rows, dtype=np.int64)):
            tables, which[t] = self._tables(row)
            u[t] = self.rng.random(len(row))
        return KernelRows(tables, which, u)

    def _tables(self, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tables to act from, and each game's among them.

        In ``switch`` mode a game chooses its primitive as it enters a region, with one
        uniform per game entering.
        """
        region = row // self.space.region_length
        if self.mode == "mixture":
            return self._mixtures, region
        if self._current is None or len(self._current) != len(row):
            self._current = np.full(len(row), -1)
        entering = (row % self.space.region_length == 0) | (self._current < 0)
        if entering.any():
            w = self.weights[region[entering]]
            u = self.rng.random(int(entering.sum()))
            self._current[entering] = (
                (u[:, None] >= np.cumsum(w, axis=1)).sum(axis=1).clip(max=len(self.names) - 1)
            )
        return self.tables, self._current


def _before(
    primitives: Sequence[TabularPolicy], rules: Rules, context: Context
) -> tuple[np.ndarray, np.ndarray | None]:
    """The weights (and mixture occupancy) of a composite of ``context``'s regions before.

    The regions from ``context.region`` on are never driven by it: placeholders.
    """
    n, n_regions = len(primitives), rules.road.n_regions
    if not 0 <= context.region < n_regions or len(context.weights) != context.region:
        raise ParameterError(
            f"a context of region {context.region} needs the weights of the "
            f"{context.region} regions before it, not {len(context.weights)}"
        )
    weights = np.full((n_regions, n), 1.0 / n)
    weights[: context.region] = context.weights
    occupancy = None
    if context.mode == "mixture":
        occupancy = np.zeros((n_regions, n, primitives[0].space.n_states))
        occupancy[: context.region] = context.occupancy
    return weights, occupancy


class _InContext(CompositePolicy):
    """The road up to a region driven by the composite of the regions before, then a primitive.

    Game ``b`` follows the composite of ``context``'s regions on the rows before the
    region, and primitive ``which[b]`` from the region's first row on.
    """

    def __init__(
        self,
        primitives: Sequence[TabularPolicy],
        rules: Rules,
        context: Context,
        which: np.ndarray,
    ) -> None:
        weights, occupancy = _before(primitives, rules, context)
        super().__init__(primitives, weights, mode=context.mode, occupancy=occupancy)
        self.entry = context.region * rules.road.region_length
        self.which = np.asarray(which, dtype=np.int64)  # as AssignedTables's
        self._all = (
            self.tables
            if context.mode == "switch"
            else np.concatenate([self.tables, self._mixtures])
        )

    def _tables(self, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tables, which = super()._tables(row)
        if tables is not self.tables:  # a region's mixture, after the primitives' tables
            which = which + len(self.tables)
        return self._all, np.where(row >= self.entry, self.which, which)


KERNEL_DRIVERS.update((CompositePolicy, _InContext))


@dataclass
class Composition:
    """Algorithm 2 on every region of a road.

    Attributes:
        road: the road's label.
        names: the primitives' names.
        weights: each region's composite weights (:attr:`Run.composite`: ``w(T+1)``, or
            the time average when nature learns), float ``(n_regions, N)``.
        occupancy: each region's state visits per primitive, float ``(n_regions, N, n_states)``:
            counted in the games (``"sampled"``; in context, on the region's rows) or
            expected per game (``"exact"``).
        log: one row per region, iteration and primitive: ``road``, ``region``,
            ``iteration``, ``primitive``, ``weight`` (``w(t)``) and
            ``game_value`` (``E[R(psi~(t), Q)]``).
        nature_log: when nature learns, the same for its strategies (a
            ``strategy`` column in place of ``primitive``), else ``None``.
        occupancy_from: per region, where its occupancy came from:
            ``"sampled"`` or ``"exact"``.
    """

    road: str
    names: list[str]
    weights: np.ndarray
    occupancy: np.ndarray
    log: pd.DataFrame
    nature_log: pd.DataFrame | None = None
    occupancy_from: list[str] | None = None

    def policy(
        self,
        primitives: Mapping[str, TabularPolicy],
        *,
        mode: str = "switch",
        seed: SeedLike = None,
    ) -> CompositePolicy:
        """The composite policy ``psi~ = w(T+1) . Psi`` on the whole road."""
        return CompositePolicy(
            [primitives[name] for name in self.names],
            self.weights,
            mode=mode,
            occupancy=self.occupancy if mode == "mixture" else None,
            names=self.names,
            seed=seed,
        )


def compose_road(
    primitives: Mapping[str, TabularPolicy],
    rules: Rules,
    nature: Callable[[], Policy],
    *,
    road: str,
    iterations: int = 1000,
    games: int = 8,
    steps: int = 25,
    seed: np.random.SeedSequence,
    driver_learner: str | Learner = "mw",
    nature_learner: str | Learner | None = None,
    nature_strategies: Mapping[str, Callable[[], Policy]] | None = None,
    occupancy: str = "sampled",
    context: str = "in-context",
    mode: str = "switch",
) -> Composition:
    """Run Algorithm 2 on every region of ``rules.road``.

    Args:
        primitives: name -> primitive.
        rules: the game on the new road.
        nature: makes nature's per-step policy (the paper's by default), when
            nature does not learn.
        road: the road's label, for the log.
        iterations: ``T``.
        games: games per primitive (and nature strategy) per iteration.
        steps: steps per game (in context, ``games * steps`` paid steps:
            :func:`region_passes`).
        seed: seeds every region's games and learners.
        driver_learner: the driver's learner (``"mw"``: the paper's).
        nature_learner: nature's learner, over ``nature_strategies``; ``None``:
            nature plays ``nature()`` and does not learn.
        nature_strategies: name -> a maker of nature's pure strategies (needed
            with a nature learner).
        occupancy: the mixture mode's ``p^i_k``: ``"sampled"``, the visit
            counts of the payoff games, or ``"exact"``, the expected visits on
            each region's exact model (a region whose model cannot be built is
            an error, never a silent fallback to the counts); isolated regions only.
        context: where each region's games are played (:data:`CONTEXTS`, module
            docstring): ``"in-context"`` where it lies on the road, or ``"isolated"``.
        mode: in context, the composite's mode on the regions before (:data:`MODES`).

    The composite's weights of each region are :attr:`Run.composite`: the last ones
    against a fixed nature, the time average when nature learns.
    """
    if occupancy not in OCCUPANCIES:
        raise ParameterError(f"occupancy must be one of {OCCUPANCIES}, not {occupancy!r}")
    if context not in CONTEXTS:
        raise ParameterError(f"context must be one of {CONTEXTS}, not {context!r}")
    if mode not in MODES:
        raise ParameterError(f"mode must be one of {MODES}, not {mode!r}")
    if occupancy == "exact" and context != "isolated":
        raise ParameterError(
            "the exact occupancy is that of a region alone: compose isolated regions for it"
        )
    names = list(primitives)
    policies = [primitives[name] for name in names]
    if nature_learner is not None and not nature_strategies:
        raise ParameterError("a nature learner needs the nature strategies it mixes")
    strategy_names = list(nature_strategies or {})
    tables = _stack(policies)  # once, for every region
    space = policies[0].space
    # the payoff games count their visits in place, region by region
    occupancies = np.zeros((rules.road.n_regions, len(policies), space.n_states))
    weights, sources, frames, nature_frames = [], [], [], []
    for region, region_seed in enumerate(seed.spawn(rules.road.n_regions)):
        opponent = (
            nature()
            if nature_learner is None
            else [nature_strategies[name]() for name in strategy_names]
        )
        if context == "isolated":
            game, where, passes, paid = region_rules(rules, region), None, games, steps
        else:
            game, paid = rules, rules.road.region_length
            passes = region_passes(paid, games=games, steps=steps)
            where = Context(
                region,
                np.reshape(weights, (region, len(policies))),
                mode,
                occupancies[:region] if mode == "mixture" else None,
            )
        payoffs = sample_payoffs(
            policies,
            game,
            opponent,
            iterations=iterations,
            games=passes,
            steps=paid,
            seed=region_seed,
            tables=tables,
            visits=occupancies[region],
            context=where,
        )
        run = compose(
            payoffs.rewards, driver=driver_learner, nature=nature_learner, seed=region_seed
        )
        weights.append(run.composite)
        if occupancy == "exact":  # asked for: a region without an exact model is an error
            try:
                occupancies[region] = exact_occupancy(policies, game, opponent, steps=steps)
            except ParameterError as err:
                raise ParameterError(
                    f"road {road}, region {region}: no exact occupancy ({err}); compose with "
                    "the sampled occupancy (--solver mc) instead"
                ) from err
        sources.append(occupancy)
        frames.append(_log(road, region, names, run.weights[:-1], run.values, "primitive"))
        if run.nature_weights is not None:
            nature_frames.append(
                _log(road, region, strategy_names, run.nature_weights[:-1], run.values, "strategy")
            )
    nature_log = pd.concat(nature_frames, ignore_index=True) if nature_frames else None
    return Composition(
        road,
        names,
        np.array(weights),
        occupancies,
        pd.concat(frames, ignore_index=True),
        nature_log,
        sources,
    )


def _log(
    road: str,
    region: int,
    names: Sequence[str],
    weights: np.ndarray,
    values: np.ndarray,
    column: str,
) -> pd.DataFrame:
    iterations = len(values)
    return pd.DataFrame(
        {
            "road": road,
            "region": region,
            "iteration": np.repeat(np.arange(1, iterations + 1), len(names)),
            column: np.tile(list(names), iterations),
            "weight": weights.ravel(),
            "game_value": np.repeat(values, len(names)),
        }
    )
