"""The compiled play: the step kernel, ``play_states`` and MC control's bookkeeping.

Each fast path is checked against the slow one it replaces, with ``array_equal``:
the same games (states, actions, cars, rewards), the same draws (the generators
end in the same state), the same sums.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import roads

import scenarios
from nature_game import Rules
from nature_game.game.features import feature_map
from nature_game.learning.mc_control import MonteCarloControl, _first_visit_returns
from nature_game.learning.mwal import _add_visits
from nature_game.policies.episodes import Episodes
from nature_game.policies.nature import Mixture, Nature, NoCars, RandomLane, TwoCars, nature_policy
from nature_game.policies.policy import RandomDriver
from nature_game.policies.stacked import Assigned, AssignedTables
from nature_game.policies.tabular import (
    StateSpace,
    TabularPolicy,
    kernel_space,
    sample_actions,
    table_rows,
)

NATURES = ["mixture", "random_lane", "random_paved_lane", "two_cars", "none"]


def random_tables(space, count, seed):
    tables = np.random.default_rng(seed).random((count, space.n_states, 3))
    return tables / tables.sum(axis=2, keepdims=True)


def slow_states(episodes, steps):
    """What ``play_states`` gives, from ``play`` (the policies acting step by step)."""
    return list(episodes.play_outcomes(steps, kernel_space(episodes.driver)))


def assert_same_play(make_driver, nature, rules, *, games=64, steps=40, seed=3):
    fast = Episodes(rules, nature_policy(nature), make_driver(), games=games, seed=seed)
    slow = Episodes(rules, nature_policy(nature), make_driver(), games=games, seed=seed)
    assert fast.compiled
    for ours, theirs in zip(fast.play_states(steps), slow_states(slow, steps), strict=True):
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(a, b)
    for name in ("row", "lane", "distance"):
        np.testing.assert_array_equal(getattr(fast.engine, name), getattr(slow.engine, name))
    assert fast.engine.steps == slow.engine.steps == steps
    # the same draws: every generator in the same state (each policy's, side by side)
    for ours, theirs in zip(
        [fast.driver, *getattr(fast.driver, "policies", [])],
        [slow.driver, *getattr(slow.driver, "policies", [])],
        strict=True,
    ):
        assert ours.rng.random() == theirs.rng.random()
    assert fast.nature.rng.random() == slow.nature.rng.random()


@pytest.mark.parametrize("nature", NATURES)
@pytest.mark.parametrize("road", ["R3", "fig4", "R7"])
def test_play_states_is_play_for_a_tabular_driver(nature, road):
    rules = Rules(scenarios.get(road))
    space = StateSpace.of(rules)
    (table,) = random_tables(space, 1, seed=len(road))
    assert_same_play(lambda: TabularPolicy(table, space), nature, rules)


@pytest.mark.parametrize("nature", ["mixture", "two_cars"])
def test_play_states_is_play_for_a_stack_of_tables(nature):
    rules = Rules(scenarios.get("R3"))
    space = StateSpace.of(rules)
    tables = random_tables(space, 4, seed=1)
    which = np.arange(64) % 4
    assert_same_play(lambda: AssignedTables(tables, space, which), nature, rules)


@settings(max_examples=25, deadline=None)
@given(roads(max_lanes=4, region_lengths=(1, 2)), st.integers(2, 4), st.integers(0, 2**16))
def test_property_play_states_is_play_on_random_roads(road, horizon, seed):
    rules = Rules(road, horizon=horizon, max_spawn=min(2, road.lanes))
    space = StateSpace.of(rules)
    (table,) = random_tables(space, 1, seed=seed)
    nature = "mixture" if road.lanes >= 2 else "random_lane"
    assert_same_play(lambda: TabularPolicy(table, space), nature, rules, games=16, steps=25)


def test_play_states_falls_back_to_play_where_the_kernel_does_not_apply():
    """A user's car strategy, a terrain strategy, terrain control: the generic play."""
    rules = Rules(scenarios.get("R3"))
    space = StateSpace.of(rules)
    (table,) = random_tables(space, 1, seed=2)

    def custom():
        return Nature(Mixture([RandomLane(0.4), UserTwoCars(0.6)]))

    episodes = Episodes(rules, custom(), TabularPolicy(table, space), games=8, seed=0)
    assert not episodes.compiled
    slow = Episodes(rules, custom(), TabularPolicy(table, space), games=8, seed=0)
    for ours, theirs in zip(episodes.play_states(10), slow_states(slow, 10), strict=True):
        np.testing.assert_array_equal(ours.state, theirs.state)
    terrain = Rules(scenarios.get("R3"), terrain_control=True)
    for nature in (Nature("mixture", "pothole"), Nature("mixture")):
        episodes = Episodes(terrain, nature, TabularPolicy(table, space), games=8, seed=0)
        assert not episodes.compiled
        assert len(list(episodes.play_states(5))) == 5


class UserTwoCars(TwoCars):
    """A subclass may change the rule, so the kernel does not play it."""


def test_play_states_needs_a_tabular_driver():
    from nature_game.policies.rollout import driver_policy

    rules = Rules(scenarios.get("R1"))
    episodes = Episodes(rules, nature_policy("mixture"), driver_policy("expert"), games=2, seed=0)
    with pytest.raises(ValueError, match="needs a tabular driver"):
        next(episodes.play_states(1))


def test_mc_control_plays_on_its_groups_as_on_the_full_table():
    """The groups' table and index give the states, actions and pairs of the full policy."""
    rules = Rules(scenarios.get("R3"))
    control = MonteCarloControl(rules, nature_policy("mixture"), games=32, credit=5, seed=0)
    control.solve(np.array([0.1, 0.2, 0.3, 0.2, 0.1, 1.0]))
    weights = np.array([0.3, 0.1, 0.2, 0.1, 0.0, 0.5])
    groups = control.groups
    grouped = TabularPolicy(control._group_table(weights), groups)
    full = control.policy(weights)
    np.testing.assert_array_equal(full.table, grouped.table[groups.of_state])
    fast = Episodes(rules, nature_policy("mixture"), grouped, games=32, seed=4)
    slow = Episodes(rules, nature_policy("mixture"), full, games=32, seed=4)
    for ours, (observation, action, _) in zip(fast.play_states(30), slow.play(30), strict=True):
        np.testing.assert_array_equal(ours.state, groups.index(observation))
        np.testing.assert_array_equal(ours.action, action)


def numpy_first_visits(pairs, phi, gamma, n_pairs):
    """MC control's first-visit sums as numpy wrote them: np.unique, then np.bincount."""
    games, credit = pairs.shape
    steps, _, k = phi.shape
    returns = np.zeros((games, k))
    for t in range(steps - 1, credit - 1, -1):
        returns = phi[t] + gamma * returns
    credited = np.empty((credit, games, k))
    for t in range(credit - 1, -1, -1):
        returns = phi[t] + gamma * returns
        credited[t] = returns
    keys = (np.arange(games)[:, None] * n_pairs + pairs).ravel()
    _, first = np.unique(keys, return_index=True)
    pair = pairs.ravel()[first]
    game, t = np.divmod(first, credit)
    gains = credited.reshape(-1, k).take(t * games + game, axis=0)
    counts = np.bincount(pair, minlength=n_pairs)
    sums = np.stack(
        [np.bincount(pair, weights=gains[:, j], minlength=n_pairs) for j in range(k)], axis=1
    )
    return counts, sums


def plain_phi(lane, paved, collision, lanes, fmap):
    """The features of docs/game.md by hand: one column per lane, on_paved, no_collision."""
    columns = [lane[..., None] == np.arange(lanes)] if fmap.lanes else []
    if fmap.paved:
        columns.append(paved[..., None])
    columns.append(~collision[..., None])
    return np.concatenate(columns, axis=-1).astype(np.float64)


def random_states(rng, shape, lanes):
    return (
        rng.integers(0, lanes, shape),
        rng.random(shape) < 0.5,
        rng.random(shape) < 0.2,
    )


@settings(max_examples=40, deadline=None)
@given(
    st.integers(1, 150),  # more than one block of episodes side by side (64)
    st.integers(1, 12),
    st.integers(0, 8),
    st.sampled_from(["lanes", "terrain", "lanes+terrain"]),
    st.integers(1, 6),
    st.integers(1, 40),
    st.floats(0, 0.99),
    st.integers(0, 2**32 - 1),
)
def test_property_first_visit_sums_are_numpys_bit_for_bit(
    games, credit, tail, features, lanes, n_pairs, gamma, seed
):
    rng = np.random.default_rng(seed)
    fmap = feature_map(features)
    pairs = rng.integers(0, n_pairs, (games, credit))
    lane, paved, collision = random_states(rng, (credit + tail, games), lanes)
    k = len(fmap.names(lanes))
    counts = np.zeros(n_pairs, dtype=np.int64)
    sums = np.zeros((n_pairs, k))
    arguments = fmap.kernel_arguments(lanes)
    _first_visit_returns(pairs, lane, paved, collision, *arguments, gamma, counts, sums)
    phi = plain_phi(lane, paved, collision, lanes, fmap)
    expected_counts, expected_sums = numpy_first_visits(pairs, phi, gamma, n_pairs)
    np.testing.assert_array_equal(counts, expected_counts)
    np.testing.assert_array_equal(sums, expected_sums)


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from(["lanes", "terrain", "lanes+terrain"]),
    st.integers(1, 6),
    st.integers(1, 50),
    st.floats(0, 1),
    st.integers(0, 2**32 - 1),
)
def test_property_compiled_features_are_the_plain_statement(features, lanes, n, discount, seed):
    rng = np.random.default_rng(seed)
    fmap = feature_map(features)
    lane, paved, collision = random_states(rng, n, lanes)
    expected = plain_phi(lane, paved, collision, lanes, fmap)
    np.testing.assert_array_equal(fmap.values(lane, paved, collision, lanes), expected)
    total = rng.random(expected.shape)
    plain = total + discount * expected  # the numpy statement add_discounted replaces
    fmap.add_discounted(total, discount, lane, paved, collision, lanes)
    np.testing.assert_array_equal(total, plain)


@given(st.integers(1, 40), st.integers(1, 30), st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_property_discounted_visits_are_bincounts_step_after_step(n_states, games, steps, seed):
    rng = np.random.default_rng(seed)
    occupancy, counts = np.zeros(n_states), np.zeros(n_states, dtype=np.int64)
    expected = np.zeros(n_states)
    for discount in 0.9 ** np.arange(steps):
        state = rng.integers(0, n_states, games)
        _add_visits(occupancy, counts, state, discount)
        expected += np.bincount(state, minlength=n_states) * discount
    np.testing.assert_array_equal(occupancy, expected)
    assert not counts.any()
    with pytest.raises(IndexError, match="a state outside the space"):
        _add_visits(occupancy, counts, np.array([n_states]), 1.0)


def test_a_lane_outside_the_road_has_no_features():
    fmap = feature_map("lanes")
    with pytest.raises(IndexError, match="a lane outside the road"):
        fmap.values(np.array([0, 3]), np.ones(2, bool), np.zeros(2, bool), 3)
    with pytest.raises(ValueError, match="one per state"):
        fmap.values(np.array([0, 1]), np.ones(3, bool), np.zeros(2, bool), 3)
    with pytest.raises(ValueError, match=r"total must be C-contiguous float \(2, 4\)"):
        total = np.zeros((2, 4), dtype=np.float32)
        fmap.add_discounted(total, 0.5, np.array([0, 1]), np.ones(2, bool), np.zeros(2, bool), 3)


@given(st.integers(1, 50), st.integers(0, 2**32 - 1))
def test_property_sampled_actions_are_the_inverse_cdf(n, seed):
    rng = np.random.default_rng(seed)
    p = rng.random((n, 3)) * rng.integers(0, 2, (n, 3))
    p[p.sum(axis=1) == 0] = 1.0
    p /= p.sum(axis=1, keepdims=True)
    u = np.random.default_rng(seed).random(n)
    expected = (u >= p[:, 0]).astype(np.int64) + (u >= p[:, 0] + p[:, 1])
    np.testing.assert_array_equal(sample_actions(p, np.random.default_rng(seed)), expected)
    rows = rng.integers(0, n, n)
    np.testing.assert_array_equal(table_rows(p, rows), p[rows])


def test_a_state_outside_the_table_is_an_index_error():
    space = StateSpace(2, 1, 1)
    policy = TabularPolicy.uniform(space, seed=0)
    with pytest.raises(IndexError, match="outside the policy's table"):
        policy.act_states(np.array([0, space.n_states]))


def test_assigned_tabular_policies_act_as_they_would_alone():
    rules = Rules(scenarios.get("R3"))
    space = StateSpace.of(rules)
    tables = random_tables(space, 3, seed=5)
    which = np.array([0, 1, 2, 0, 1, 2, 2, 2])

    def members():  # three tables and a policy of another kind
        return [TabularPolicy(t, space) for t in tables] + [RandomDriver()]

    mixed = np.append(which, 3)
    together = Assigned(members(), mixed).bind(rules).reset(7)
    apart = Assigned(members(), mixed).bind(rules).reset(7)
    observation = space.observation(np.random.default_rng(0).integers(0, space.n_states, 9))
    info = {"row": np.zeros(9, dtype=np.int64), "lane": observation[:, 0]}
    expected = np.empty(9, dtype=np.int64)
    for policy, index in zip(apart.policies, apart.groups, strict=True):
        expected[index] = policy.act_batch(observation[index], {})
    np.testing.assert_array_equal(together.act_batch(observation, info), expected)


def test_features_can_be_written_into_an_array():
    fmap = feature_map("lanes+terrain")
    lane, paved, collision = np.array([0, 2, 1]), np.array([True, False, True]), np.zeros(3, bool)
    out = np.full((3, 5), 7.0)
    assert fmap.values(lane, paved, collision, 3, out=out) is out
    np.testing.assert_array_equal(out, fmap.values(lane, paved, collision, 3))
    with pytest.raises(ValueError, match="C-contiguous"):
        fmap.values(lane, paved, collision, 3, out=np.zeros((5, 3)).T)


def test_a_mixture_of_built_ins_and_no_cars_is_compiled():
    assert Nature(Mixture([NoCars(), TwoCars(0.3)])).compiled
    assert not Nature(Mixture([RandomLane(), UserTwoCars()])).compiled


@pytest.mark.parametrize("mode", ["switch", "mixture"])
def test_play_states_is_play_for_primitives_and_a_composite_side_by_side(mode):
    """The assessment's driver: each primitive and the composite in their own games."""
    from nature_game.learning.composition import CompositePolicy

    rules = Rules(scenarios.get("fig4"))
    space = StateSpace.of(rules)
    tables = random_tables(space, 3, seed=9)
    regions = rules.road.n_regions
    weights = np.random.default_rng(1).dirichlet(np.ones(3), size=regions)
    occupancy = np.random.default_rng(2).random((regions, 3, space.n_states))

    def driver():
        primitives = [TabularPolicy(t, space) for t in tables]
        composite = CompositePolicy(primitives, weights, mode=mode, occupancy=occupancy)
        return Assigned([*primitives, composite], np.repeat(np.arange(4), 6))

    assert_same_play(driver, "mixture", rules, games=24, steps=60)
    mixed = Assigned([TabularPolicy(tables[0], space), RandomDriver()], np.arange(24) % 2)
    episodes = Episodes(rules, nature_policy("mixture"), mixed, games=24, seed=0)
    assert not episodes.compiled  # a policy the kernel cannot play: the step-by-step play
