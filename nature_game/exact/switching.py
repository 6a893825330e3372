r"""Nature's best response to the switch composite, bracketed exactly.

The ``switch`` composite (``nature_game.learning.composition.CompositePolicy``, the
project's default mode) draws one primitive from a region's weights as the driver enters
the region (its first row, and at the start) and follows it through the region. Its
action in a state depends on that hidden draw, so it has no action distribution per state
and nature's best response to it is a partially observed problem (nature does not see the
draw; Kaelbling, Littman & Cassandra 1998). This module brackets it exactly, on the
*augmented chain* whose state is ``(s, i)``: the exact model's state ``s``
(:mod:`nature_game.exact.model`) and the primitive ``i`` drawn for the current region,
redrawn from the weights of the region entered whenever a step enters a region's first
row. Against the switch composite, every nature that sees the state (and, for the upper
bracket, the draw) faces a finite Markov chain on these states, of ``N`` times the model's
states.

* **informed** (:attr:`SwitchExploitability.value_informed`): nature that also sees the
  draw, in the class of ``budget`` (:mod:`nature_game.exact.best_response`), faces an MDP
  on the augmented states, solved as the best response's MDP is (the same Gauss-Seidel
  sweep, row by row from the last, the draw's renewal pooled after each region's first row).
  No nature that sees only the state does better, so its value is a lower bound of the
  driver's value against the best blind nature, and ``value_reference - value_informed``
  (:attr:`~SwitchExploitability.exploitability_high`) an upper bound of the exploitability.
* **blind** (:attr:`SwitchExploitability.value_blind`): the exact value, on the augmented
  chain, of the best of a few stationary natures that see only the state: nature's best
  response to the composite's average action per state under the draw's prior (each
  region's weights), to any ``start_from`` driver given (the mixture composite, say), and
  ``rounds`` times to its average under the draw's *posterior* given the state (the
  augmented chain's discounted occupancy under the best nature so far, normalised per
  state). Each is a nature that exists, so ``value_reference - value_blind``
  (:attr:`~SwitchExploitability.exploitability_low`) is a lower bound of the exploitability.

Both values are normalised discounted values ``(1 - gamma) E[sum_t gamma^t r_t]`` from the
start distribution, computed by the best response's iteration with the nature held fixed
(``||v - V|| <= rho / (1 - gamma)``, ``rho`` at most :data:`EVALUATION_TOLERANCE`); the
reference, the paper's ``mixture`` at ``p = budget``, is evaluated on the augmented chain
the same way. On a road of one region with one primitive the chain is the model and the
bracket closes on that primitive's exploitability.

Example:
    >>> import numpy as np, scenarios
    >>> from nature_game import Rules
    >>> from nature_game.policies.tabular import StateSpace, TabularPolicy
    >>> rules = Rules(scenarios.get("R1"), horizon=2)
    >>> space = StateSpace.of(rules)
    >>> left = TabularPolicy(np.tile([0.8, 0.1, 0.1], (space.n_states, 1)), space)
    >>> right = TabularPolicy(np.tile([0.1, 0.1, 0.8], (space.n_states, 1)), space)
    >>> found = switch_exploitability(rules, [left, right], np.array([[0.5, 0.5]]), budget=0.5)
    >>> found.exploitability_low <= found.exploitability_high
    True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.exact.best_response import (
    DEFAULT_TOLERANCE,
    AnySpawnSet,
    BestResponseNature,
    _budget,
    _driver,
    _gamma,
    _NatureMDP,
    best_response_nature,
)
from nature_game.exact.model import (
    _CHUNK,
    DEFAULT_MAX_STATES,
    DriverSpec,
    ExactModel,
    NatureSpec,
    _check_probabilities,
    _nature_side,
    action_table,
    build_model,
)
from nature_game.game.rules import Rules
from nature_game.policies.nature import spawn_sets
from nature_game.policies.tabular import N_ACTIONS

__all__ = ["EVALUATION_TOLERANCE", "SwitchExploitability", "switch_exploitability"]

#: How far (``2 rho``) the iteration that evaluates a fixed nature may leave a value.
EVALUATION_TOLERANCE = 1e-9
#: The posterior's occupancy is summed until ``gamma^t`` falls below this (it only guides
#: the choice of a blind nature, whose value is then computed exactly).
_OCCUPANCY_TAIL = 1e-4
_MAX_SWEEPS = 10_000


class _SwitchMDP(_NatureMDP):
    """Nature's MDP against a switch composite on the augmented chain (module docstring).

    Augmented state ``i * S + s`` is model state ``s`` with primitive ``i`` drawn; state
    ``N * S + s`` of a region's first row holds the draw's renewal ``sum_i w_i V(i * S + s)``
    (``w`` the region's weights), which every step into the row reads. A sweep backs up
    the rows from the last to the first, every draw of a row together, and pools a first
    row as soon as it is backed up, so each row reads the values of the next, updated.
    """

    def __init__(
        self,
        model: ExactModel,
        tables: np.ndarray,
        weights: np.ndarray,
        budget: float,
        gamma: float,
    ) -> None:
        super().__init__(model, tables[0], budget, gamma)
        draws, states = len(tables), model.n_states
        cells = states // model.n_configs
        region_length = model.rules.road.region_length
        cell_row = model.row[:: model.n_configs]
        entry = cell_row % region_length == 0
        step = self.next_cell
        self.next_cell = np.ascontiguousarray(
            np.concatenate(
                [
                    np.where(entry[step], draws * cells + step, i * cells + step)
                    for i in range(draws)
                ]
            )
        )
        self.pi = np.ascontiguousarray(np.concatenate([*tables, np.zeros((states, N_ACTIONS))]))
        self.r_pi = np.concatenate(
            [*(np.sum(t * model.reward, axis=1) for t in tables), np.zeros(states)]
        )
        self.draws, self.states, self.model = draws, states, model
        width = states // model.rules.road.length  # a row's states, numbered together
        self.groups, self.pools = [], []
        for row in range(model.rules.road.length - 1, -1, -1):
            row_cells = np.flatnonzero(cell_row == row)
            order = np.concatenate([i * cells + row_cells for i in range(draws)])
            self.groups.append(order.astype(np.int64))
            pool = weights[row // region_length] if row % region_length == 0 else None
            self.pools.append((slice(row * width, (row + 1) * width), pool))

    def settle(self, values: np.ndarray, group: int) -> None:
        """After a region's first row: its renewal, ``sum_i w_i V(i * S + s)``, pooled."""
        states, pool = self.pools[group]
        if pool is not None:
            drawn = values[: self.draws * self.states].reshape(self.draws, self.states)
            values[self.draws * self.states :][states] = pool @ drawn[:, states]

    def start_value(self, values: np.ndarray) -> float:
        """The normalised value from the start (row 0, a region's first: pooled)."""
        return float((1 - self.gamma) * self.model.start() @ values[self.draws * self.states :])

    def evaluate(self, choice: np.ndarray | None = None, spawn: np.ndarray | None = None) -> float:
        """The start value of the nature of ``choice`` (augmented) or ``spawn`` (per state)."""
        solved = self.solve(EVALUATION_TOLERANCE, _MAX_SWEEPS, choice=choice, spawn=spawn)
        return self.start_value(solved.values)

    def blind(self, choice: np.ndarray) -> np.ndarray:
        """A blind nature's choice per model state, as a choice per augmented state."""
        return np.concatenate([np.tile(choice, self.draws), np.zeros(self.states, np.int64)])

    def occupancy(self, tables: np.ndarray, weights: np.ndarray, choice: np.ndarray) -> np.ndarray:
        """The chain's discounted occupancy per draw against a blind nature, ``(N, S)``.

        ``sum_t gamma^t P(s_t = s, i_t = i)`` from the start, propagated a step at a time
        (the mass of step ``t`` lies on row ``t mod L``) until ``gamma^t`` is below
        :data:`_OCCUPANCY_TAIL`; ``weights`` are each state's region weights, ``(S, N)``.
        """
        model, budget = self.model, self.budget
        n_configs, length = model.n_configs, model.rules.road.length
        width = self.states // length
        cells = self.states // n_configs
        step_cell = self.next_cell[:cells] % cells  # the draw's own cells, pooled or not
        draw = np.arange(self.draws)[:, None] * width
        mass = weights[:width].T * model.start()[:width]
        occupancy = np.zeros((self.draws, self.states))
        discount, t = 1.0, 0
        while discount >= _OCCUPANCY_TAIL:
            row, after = t % length, (t + 1) % length
            here = slice(row * width, (row + 1) * width)
            occupancy[:, here] += discount * mass
            cell, config = np.divmod(np.arange(here.start, here.stop), n_configs)
            moved = np.zeros(self.draws * width)
            for k, chance in ((np.zeros_like(cell), 1 - budget), (choice[here], budget)):
                spawned = self.successors[config, k] - after * width
                for a in range(N_ACTIONS):
                    to = draw + (step_cell[cell, a] * n_configs + spawned)
                    flow = mass * tables[:, here, a]
                    moved += chance * np.bincount(to.ravel(), flow.ravel(), minlength=len(moved))
            moved = moved.reshape(self.draws, width)
            if after % model.rules.road.region_length == 0:  # the draw renewed
                moved = weights[after * width : (after + 1) * width].T * moved.sum(axis=0)
            mass, discount, t = moved, discount * self.gamma, t + 1
        return occupancy


@dataclass(frozen=True)
class SwitchExploitability:
    """The switch composite's exploitability, bracketed (module docstring).

    Attributes:
        budget: the class (and the reference's spawn probability ``p``).
        gamma: the discount.
        value_reference: the composite's normalised value against the paper's ``mixture``
            at ``p = budget``, on the augmented chain.
        value_informed: against nature's best response that sees the draw: no lower
            than the optimum less ``residual``, and no higher than the value against any
            nature that does not see it.
        value_blind: against the best state-only nature found (such a nature exists).
        exploitability_low: ``value_reference - value_blind``, a lower bound.
        exploitability_high: ``value_reference - value_informed``, an upper bound (within
            ``residual``).
        residual: how far ``value_informed`` may be above the informed optimum.
        rounds: the posterior rounds tried for the blind nature.
        nature: the blind nature of ``value_blind``, bound to the game, to play against
            the composite: nature's best response to the average action table it was
            chosen for (its own ``value`` is that table's, not the composite's).
    """

    budget: float
    gamma: float
    value_reference: float
    value_informed: float
    value_blind: float
    exploitability_low: float
    exploitability_high: float
    residual: float
    rounds: int
    nature: BestResponseNature = field(repr=False, compare=False)

    def as_dict(self) -> dict[str, Any]:
        """The fields by name, but the nature."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "nature"}


def _spawn_table(model: ExactModel, nature: NatureSpec, p: float) -> np.ndarray:
    """A stationary nature's spawn distribution in every state of ``model``, ``(S, K)``.

    Over the model's ``K`` lane sets (:meth:`ExactModel.successors`' columns), from the
    nature's ``spawn_probabilities`` as :func:`~nature_game.exact.model.build_model` reads
    them, and checked as it checks them.
    """
    rules = model.rules
    name, spawn_probabilities, _ = _nature_side(nature, rules, p)
    set_lanes = rules.set_lanes()
    sets = len(spawn_sets(rules.lanes, model.cap))
    out = np.empty((model.n_states, sets))
    observations = model.nature_observations()
    for start in range(0, model.n_states, _CHUNK):
        chunk = slice(start, start + _CHUNK)
        seen = observations[chunk]
        probs = np.asarray(spawn_probabilities(seen), dtype=np.float64)
        _check_probabilities(probs, seen, rules, set_lanes, set_lanes.sum(axis=1), model.cap, name)
        out[chunk] = probs[:, :sets]
    return out


def _blend(tables: np.ndarray, weights: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """``sum_i w[i, s] tables[i, s] / sum_i w[i, s]`` per state: an average action table.

    With ``prior`` (each state's region weights, ``(N, S)``) where ``w`` has no mass.
    """
    total = weights.sum(axis=0)
    weights = np.where(total > 0, weights / np.where(total > 0, total, 1), prior)
    return np.einsum("is,isa->sa", weights, tables)


def switch_exploitability(
    rules: Rules,
    primitives: Sequence[DriverSpec],
    weights: np.ndarray,
    *,
    budget: float = 1.0,
    gamma: float = 0.9,
    start_from: Sequence[DriverSpec] = (),
    rounds: int = 2,
    tolerance: float = DEFAULT_TOLERANCE,
    max_states: int = DEFAULT_MAX_STATES,
) -> SwitchExploitability:
    """The switch composite's exploitability, bracketed (see the module docstring).

    Args:
        rules: the game (the composite's road).
        primitives: the composite's primitives, drivers with action probabilities (its
            tabular policies), in the order of ``weights``' columns.
        weights: each region's weights, float ``(n_regions, N)``.
        budget: nature's class and the reference's ``p``.
        gamma: the discount.
        start_from: drivers with action probabilities (the mixture composite, say) whose
            best responses are tried as the blind nature too.
        rounds: the posterior rounds of the blind nature.
        tolerance: the informed best response's (``residual`` is at most this).
        max_states: refuse a model with more states
            (:class:`~nature_game.exact.model.ModelTooLargeError`).

    Raises:
        ParameterError: as :func:`~nature_game.exact.best_response.exploitability`, and for
            weights that are no distribution per region of the road.
        ModelTooLargeError: where the model has more than ``max_states`` states.
    """
    budget, gamma = _budget(budget), _gamma(gamma)
    weights = np.asarray(weights, dtype=np.float64)
    if (
        weights.shape != (rules.road.n_regions, len(primitives))
        or not np.allclose(weights.sum(axis=1), 1)
        or weights.min() < 0
    ):
        raise ParameterError(
            f"a switch composite needs a distribution over its {len(primitives)} primitives "
            f"for each of the road's {rules.road.n_regions} regions, not weights of shape "
            f"{weights.shape}"
        )
    model = build_model(rules, AnySpawnSet(rules), max_states=max_states)
    tables = np.stack([action_table(model, _driver(p)) for p in primitives])
    mdp = _SwitchMDP(model, tables, weights, budget, gamma)
    value_reference = mdp.evaluate(spawn=_spawn_table(model, "mixture", budget))
    informed = mdp.solve(tolerance, _MAX_SWEEPS)
    value_informed = mdp.evaluate(choice=informed.choice)

    def respond(table: np.ndarray) -> np.ndarray:
        return _NatureMDP(model, table, budget, gamma).solve(tolerance, _MAX_SWEEPS).choice

    state_weights = weights[model.row // rules.road.region_length]  # (S, N)
    prior = state_weights.T
    answered = [_blend(tables, prior, prior)]
    answered += [action_table(model, _driver(d)) for d in start_from]
    choices = [respond(table) for table in answered]
    values = [mdp.evaluate(choice=mdp.blind(c)) for c in choices]
    for _ in range(rounds):
        best = choices[int(np.argmin(values))]
        answered.append(_blend(tables, mdp.occupancy(tables, state_weights, best), prior))
        choices.append(respond(answered[-1]))
        values.append(mdp.evaluate(choice=mdp.blind(choices[-1])))
    best = int(np.argmin(values))
    nature = best_response_nature(
        rules,
        answered[best],
        budget=budget,
        gamma=gamma,
        tolerance=tolerance,
        max_states=max_states,
    )
    return SwitchExploitability(
        budget,
        gamma,
        value_reference,
        value_informed,
        values[best],
        value_reference - values[best],
        value_reference - value_informed,
        2 * informed.rho,
        rounds,
        nature,
    )
