"""Nature's built-in strategies (docs/game.md) and the random driver, batched and single."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import roads

import nature_game
import scenarios
from nature_game import (
    Engine,
    Nature,
    ParameterError,
    RandomDriver,
    Rules,
    UnknownNameError,
    nature_policy,
)
from nature_game.game import kernels
from nature_game.policies.nature import (
    CarStrategy,
    Mixture,
    NoCars,
    RandomLane,
    RandomPavedLane,
    TwoCars,
)

CAR_NAMES = ["random_lane", "random_paved_lane", "two_cars", "mixture", "none"]


def play(policy, rules, *, batch=256, steps=200, seed=0):
    """Run ``policy`` for nature with a staying driver; return every step's spawned lanes."""
    engine = Engine(rules, batch_size=batch)
    engine.reset(seed=seed)
    policy.bind(rules).reset(seed)
    spawned = []
    for _ in range(steps):
        step = engine.step(policy.act(engine.nature_view()), np.ones(batch, dtype=np.int64))
        spawned.append(step.spawned)
    return np.stack(spawned)  # (steps, batch, lanes)


def binomial_ok(successes, trials, p, sigmas=5):
    return abs(successes - trials * p) <= sigmas * np.sqrt(trials * p * (1 - p)) + 1


@pytest.mark.parametrize("name", CAR_NAMES)
@given(road=roads(max_lanes=5), seed=st.integers(0, 2**32 - 1), horizon=st.integers(1, 6))
def test_property_every_strategy_keeps_to_the_mask(name, road, seed, horizon):
    rules = Rules(road, horizon=horizon, max_spawn=min(2, road.lanes))
    if name in ("two_cars", "mixture") and rules.max_spawn < 2:
        return
    # the engine checks every action against the mask and raises if one breaks it
    play(nature_policy(name), rules, batch=8, steps=3 * road.length, seed=seed)


def test_spawn_rate_is_p():
    # horizon 1: a car holds its lane for one step, so a free lane is always there
    rules = Rules(scenarios.get("R2"), horizon=1)
    for p in (0.0, 0.2, 0.5, 1.0):
        spawned = play(nature_policy("random_lane", p=p), rules, steps=50)
        steps_with_a_car = int(spawned.any(axis=2).sum())
        assert spawned.sum(axis=2).max() <= 1
        assert binomial_ok(steps_with_a_car, spawned.shape[0] * spawned.shape[1], p), (
            p,
            steps_with_a_car,
        )


def test_random_lane_is_uniform_over_free_lanes():
    rules = Rules(scenarios.get("R2"))
    spawned = play(nature_policy("random_lane", p=1.0), rules, batch=512, steps=1)
    counts = spawned[0].sum(axis=0)  # the first step: every lane free
    assert counts.sum() == 512
    assert all(binomial_ok(c, 512, 0.2) for c in counts), counts


def test_random_paved_lane_prefers_paved_spawn_rows():
    # R3: lanes 1 and 3 paved on every row; horizon 1 leaves one of them free each step
    spawned = play(nature_policy("random_paved_lane", p=1.0), Rules(scenarios.get("R3"), horizon=1))
    lanes = spawned.sum(axis=(0, 1))
    assert lanes[[0, 2, 4]].sum() == 0 < lanes[1] and lanes[3] > 0
    # with both paved lanes taken, the car goes to another free lane
    rules = Rules(scenarios.get("R3"))
    engine = Engine(rules, batch_size=100)
    engine.set_state(row=0, lane=0, distance=[6, 3, 6, 2, 6])
    policy = nature_policy("random_paved_lane", p=1.0, seed=0).bind(rules)
    chosen = [rules.lanes_of(a) for a in policy.act(engine.nature_view())]
    assert set(chosen) == {(0,), (2,), (4,)}
    # on an unpaved road it falls back to any free lane
    unpaved = Rules(nature_game.Road(np.zeros((5, 5))))
    anywhere = play(nature_policy("random_paved_lane", p=1.0), unpaved, steps=1)
    assert anywhere.sum() == 256 and (anywhere.sum(axis=(0, 1)) > 0).all()


def test_random_paved_lane_judges_the_row_where_the_car_appears():
    # one paved lane, a different one on each row: the car goes where its row is paved
    rules = Rules(scenarios.get("R7"), horizon=2)
    engine = Engine(rules, batch_size=64)
    engine.reset(seed=0, row=0)
    policy = nature_policy("random_paved_lane", p=1.0, seed=1).bind(rules)
    step = engine.step(policy.act(engine.nature_view()), np.ones(64, dtype=np.int64))
    spawn_row = rules.spawn_row(0)  # the driver at row 1, the car 2 ahead: row 3
    assert spawn_row == 3
    expected = rules.road.paved[spawn_row]
    assert (step.spawned == expected).all()
    # and the car is at the road row the rule named
    assert ((engine.row + engine.distance[:, expected.argmax()]) % 5 == spawn_row).all()


def test_two_cars_spawns_two_distinct_lanes_or_one():
    rules = Rules(scenarios.get("R2"), horizon=1)
    spawned = play(nature_policy("two_cars", p=1.0), rules, steps=20)
    assert (spawned.sum(axis=2) == 2).all()  # horizon 1: every lane is free again each step
    # with one free lane it spawns one car
    engine = Engine(rules)
    engine.set_state(row=0, lane=0, distance=[1, 1, 1, 1, 2])
    policy = nature_policy("two_cars", p=1.0, seed=0).bind(rules)
    assert rules.lanes_of(policy.act(engine.nature_view())[0]) == (4,)


def test_mixture_picks_each_strategy_a_third_of_the_time():
    rules = Rules(scenarios.get("R2"), horizon=1)
    spawned = play(nature_policy("mixture", p=1.0), rules, batch=1000, steps=3)
    cars = spawned.sum(axis=2).ravel()
    # random_lane and random_paved_lane spawn 1 car, two_cars 2: so a third of steps have 2
    assert binomial_ok(int((cars == 2).sum()), cars.size, 1 / 3)
    assert set(np.unique(cars)) == {1, 2}


def test_none_spawns_nothing():
    spawned = play(nature_policy("none"), Rules(scenarios.get("R1")), steps=20)
    assert not spawned.any()


def test_same_seed_same_actions_and_global_state_is_not_used():
    rules = Rules(scenarios.get("fig4"))
    np.random.seed(0)  # noqa: NPY002 - the global state, set on purpose to show it is unused
    a = play(nature_policy("mixture"), rules, seed=9)
    np.random.seed(1)  # noqa: NPY002 - the global state, set on purpose to show it is unused
    b = play(nature_policy("mixture"), rules, seed=9)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, play(nature_policy("mixture"), rules, seed=10))


def test_one_observation_is_a_batch_of_one():
    """On the AEC env, a policy makes the same draws as on the engine with B = 1."""
    env = nature_game.env(road="fig4", terrain_control=True)
    env.reset(seed=3)
    engine = Engine(env.unwrapped.rules)
    engine.reset(seed=3)
    single = nature_policy("mixture", terrain="pothole", seed=4).bind(env.unwrapped.rules)
    batched = nature_policy("mixture", terrain="pothole", seed=4).bind(engine.rules)
    for _ in range(60):
        action = single.act(env.last()[0])
        batch_action = batched.act(engine.nature_view())
        assert isinstance(action, np.ndarray) and action.shape == (2,)
        np.testing.assert_array_equal(batch_action[0], action)
        env.step(action)
        env.step(1)
        engine.step(batch_action, [1])
    plain = nature_game.env(road="R1")
    plain.reset(seed=0)
    action = nature_policy("random_lane", seed=0).bind(plain.unwrapped.rules).act(plain.last()[0])
    assert type(action) is int


def test_terrain_strategies_choose_only_at_region_entry():
    rules = Rules(scenarios.get("fig4"), terrain_control=True)
    engine = Engine(rules, batch_size=64)
    engine.reset(seed=0)
    for name, expect in [
        ("fixed", {0}),
        ("narrowing", {0, rules.terrain.narrowing}),
        ("pothole", set(range(26))),
    ]:
        engine.reset(seed=0)
        policy = nature_policy("none", terrain=name, seed=1).bind(rules)
        chosen = set()
        for _ in range(30):
            action = policy.act(engine.nature_view())
            entering = engine.entering_region()
            assert (action[~entering, 1] == 0).all()
            chosen |= set(action[entering, 1].tolist())
            engine.step(action, np.ones(64, dtype=np.int64))
        assert chosen <= expect | {0}
        if name == "pothole":
            assert len(chosen) > 20  # 25 potholes drawn uniformly over 6 * 64 entries
        if name == "narrowing":
            assert chosen == {rules.terrain.narrowing}


def test_bad_strategies_are_refused():
    with pytest.raises(UnknownNameError, match=r"unknown nature strategy 'storm'.*mixture"):
        nature_policy("storm")
    with pytest.raises(UnknownNameError, match=r"unknown terrain strategy 'flood'.*pothole"):
        nature_policy("mixture", terrain="flood")
    with pytest.raises(ParameterError, match=r"p must be in \[0, 1\]"):
        nature_policy("random_lane", p=1.5)
    with pytest.raises(ParameterError, match="max_spawn=1"):
        nature_policy("two_cars").bind(Rules(scenarios.get("R1"), max_spawn=1))
    with pytest.raises(ParameterError, match="terrain control"):
        nature_policy("mixture", terrain="pothole").bind(Rules(scenarios.get("R1")))
    with pytest.raises(ParameterError, match="components must be car strategies"):
        Mixture(["random_lane"])
    with pytest.raises(RuntimeError, match="not bound"):
        nature_policy("mixture").act({"observation": np.zeros(7), "action_mask": np.ones(16)})


def test_custom_mixture_and_strategy_objects():
    rules = Rules(scenarios.get("R2"), horizon=1)
    policy = Nature(Mixture([NoCars(), TwoCars(1.0)]))
    cars = play(policy, rules, batch=1000, steps=2).sum(axis=2).ravel()
    assert set(np.unique(cars)) == {0, 2} and binomial_ok(int((cars == 2).sum()), cars.size, 0.5)
    assert play(Nature(RandomLane(0.0)), rules, steps=5).sum() == 0


def numpy_choose(candidates, u, lanes):
    """The lane choice in plain numpy: of ``n`` candidates, the ``floor(u n)``-th (lowest first)."""
    bits = (candidates[:, None] >> np.arange(lanes)) & 1
    j = (u * bits.sum(axis=1)).astype(np.int64)
    hit = (bits == 1) & (np.cumsum(bits, axis=1) - 1 == j[:, None])
    return hit @ (1 << np.arange(lanes))


def numpy_spawn_bits(strategy, free, paved, lanes, rng):
    """The car strategies of docs/game.md in plain numpy, drawing as the numpy strategies drew:
    each component in turn (``on``, then its lane or lanes, a row of ``B`` uniforms each),
    then the mixture's pick. The oracle of the compiled strategies."""
    n = len(free)
    if type(strategy) is Mixture:
        options = [numpy_spawn_bits(c, free, paved, lanes, rng) for c in strategy.components]
        return np.stack(options)[rng.integers(0, len(options), size=n), np.arange(n)]
    if type(strategy) not in (RandomLane, RandomPavedLane, TwoCars, NoCars):
        return strategy.spawn_bits(free, paved, lanes, rng)  # a user's: its own rule
    if type(strategy) is NoCars:
        return np.zeros(n, dtype=np.int64)
    on = rng.random(n) < strategy.p
    if type(strategy) is TwoCars:
        first = numpy_choose(free, rng.random(n), lanes)
        return (first | numpy_choose(free & ~first, rng.random(n), lanes)) * on
    candidates = free
    if type(strategy) is RandomPavedLane:
        candidates = np.where((free & paved) == 0, free, free & paved)
    return numpy_choose(candidates, rng.random(n), lanes) * on


class EveryFreeLane(CarStrategy):
    """A user's strategy (bool lanes only), for mixtures the kernel cannot play."""

    name = "every_free_lane"
    needs_spawn = 6

    def spawn(self, free, paved, rng):
        return free & (rng.random(free.shape) < 0.5)


@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 40), st.floats(0, 1))
def test_property_the_compiled_strategies_are_the_numpy_rules_bit_for_bit(seed, lanes, n, p):
    """Same lanes and the same draws (the generators end in the same state)."""
    setup = np.random.default_rng(seed)
    free = setup.integers(0, 1 << lanes, size=n)
    paved = setup.integers(0, 1 << lanes, size=n)
    strategies = [
        RandomLane(p),
        RandomPavedLane(p),
        TwoCars(p),
        NoCars(),
        Mixture(p=p),
        Mixture([NoCars(), TwoCars(p), RandomPavedLane(1 - p)]),
        Mixture([RandomLane(p), EveryFreeLane()]),
    ]
    for strategy in strategies:
        ours, oracle = np.random.default_rng(seed), np.random.default_rng(seed)
        np.testing.assert_array_equal(
            strategy.spawn_bits(free, paved, lanes, ours),
            numpy_spawn_bits(strategy, free, paved, lanes, oracle),
            err_msg=repr(strategy),
        )
        assert ours.random() == oracle.random(), strategy


@given(st.integers(0, 63), st.floats(0, 1, exclude_max=True))
def test_property_choose_lane_picks_one_candidate_uniformly(candidates, u):
    lane = kernels.choose_lane(candidates, u, *kernels.lane_tables(6))
    assert lane == numpy_choose(np.array([candidates]), np.array([u]), 6)[0]
    assert (lane == 0) == (candidates == 0) and lane & candidates == lane
    assert lane & (lane - 1) == 0  # one lane


def test_random_driver():
    rules = Rules(scenarios.get("R1"))
    driver = RandomDriver(seed=0).bind(rules)
    actions = driver.act(np.zeros((3000, 7), dtype=np.int64))
    counts = np.bincount(actions, minlength=3)
    assert all(binomial_ok(c, 3000, 1 / 3) for c in counts)
    driver.reset(0)
    np.testing.assert_array_equal(driver.act(np.zeros((3000, 7), dtype=np.int64)), actions)
    assert driver.act(np.zeros(7, dtype=np.int64)) in (0, 1, 2)
