"""Composition in context (the region where it lies on the road) and the learning nature.

The in-context payoffs of a region are what the composite then earns on that region's rows
of the real road; the isolated ones (the region as a road of its own, which repeats) are
not, on a road whose regions do not join their own ends (``fig5``: ``MEANDER_L`` then
``MEANDER_R``). With a learning nature the composite plays the time average, an
approximate equilibrium, not the last iterate.
"""

from __future__ import annotations

import numpy as np
import pytest
from support import z_bound

import scenarios
from nature_game import ParameterError, Rules, nature_policy
from nature_game.learning.composition import (
    Context,
    compose,
    compose_road,
    region_passes,
    region_rules,
    reward_scale,
    sample_payoffs,
)
from nature_game.learning.pipeline import Settings
from nature_game.policies.episodes import Episodes
from nature_game.policies.nature import PAPER_STRATEGIES, Nature
from nature_game.policies.tabular import StateSpace, TabularPolicy

#: A two-sided z at a false-alarm rate of 1e-4 per comparison (the seeds are fixed, so a
#: pass is a pass; the margin says how far from chance the agreement is asked to be).
Z = 3.89
REPLICATES, GAMES = 100, 100  # independent estimates of GAMES passes each


def _primitives(space: StateSpace) -> dict[str, TabularPolicy]:
    def tilt(p):
        return TabularPolicy(np.tile(p, (space.n_states, 1)), space)

    return {
        "left": tilt([0.7, 0.2, 0.1]),
        "stay": tilt([0.1, 0.8, 0.1]),
        "right": tilt([0.1, 0.2, 0.7]),
    }


def _compose(primitives, rules, **options):
    """Algorithm 2 on ``rules.road`` against the paper's nature (40 iterations by default)."""
    settings = dict(iterations=40, games=4, steps=5, seed=np.random.SeedSequence(0))
    return compose_road(
        primitives,
        rules,
        lambda: nature_policy("mixture"),
        road=rules.road.name or "road",
        **(settings | options),
    )


def _payoffs(primitives, rules, **options):
    """:func:`sample_payoffs` of the primitives against the paper's nature."""
    return sample_payoffs(list(primitives.values()), rules, nature_policy("mixture"), **options)


@pytest.fixture(scope="module")
def fig5():
    rules = Rules(scenarios.get("fig5"))
    primitives = _primitives(StateSpace.of(rules))
    return rules, primitives, _compose(primitives, rules)


def _replicates(rewards: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error over the iterations, each an independent estimate."""
    return rewards.mean(axis=0), rewards.std(axis=0, ddof=1) / np.sqrt(len(rewards))


def _earned(rules, policy, region, *, games, seed):
    """The composite's scaled per-step reward on ``region``'s rows, on the road's first pass."""
    length = rules.road.region_length
    episodes = Episodes(rules, nature_policy("mixture"), policy, games=games, seed=seed)
    paid = np.zeros(games)
    for t, step in enumerate(episodes.play_states((region + 1) * length)):
        if t >= region * length:
            paid += step.reward
    low, high = reward_scale(rules)
    per_game = (paid / length - low) / (high - low)
    groups = per_game.reshape(REPLICATES, -1).mean(axis=1)
    return groups.mean(), groups.std(ddof=1) / np.sqrt(REPLICATES)


@pytest.mark.parametrize("region", [0, 1, 2])  # region 0 entered from the road's start
def test_a_region_in_context_pays_what_the_composite_earns_there_and_alone_does_not(fig5, region):
    rules, primitives, composition = fig5
    length = rules.road.region_length
    inside = _payoffs(
        primitives,
        rules,
        iterations=REPLICATES,
        games=GAMES,
        steps=length,
        seed=np.random.SeedSequence(1),
        context=Context(region, composition.weights[:region]),
    ).rewards
    alone = _payoffs(  # the isolated form as composition plays it: laps of the region
        primitives,
        region_rules(rules, region),
        iterations=REPLICATES,
        games=GAMES // 5,
        steps=5 * length,
        seed=np.random.SeedSequence(2),
    ).rewards
    (inside_mean, inside_se), (alone_mean, alone_se) = _replicates(inside), _replicates(alone)
    # the same region gives different payoffs in context and alone
    gap = np.abs(inside_mean - alone_mean) / np.hypot(inside_se, alone_se)
    assert gap.max() > 2 * Z, (inside_mean, alone_mean)
    # what the in-context payoffs predict is what the composite earns on the region's rows
    w = composition.weights[region]
    policy = composition.policy(primitives)
    earned, earned_se = _earned(
        rules, policy, region, games=REPLICATES * GAMES, seed=np.random.SeedSequence(3)
    )
    predicted = w @ inside_mean
    assert abs(earned - predicted) < Z * np.hypot(earned_se, w @ inside_se), (earned, predicted)
    # and what the isolated ones predict is not
    assert abs(earned - w @ alone_mean) > Z * np.hypot(earned_se, w @ alone_se)


def test_the_road_before_a_region_is_driven_by_the_composite_in_its_mode(fig5):
    # with the first region's weights all on "right", its switch composite and its mixture
    # are both the "right" primitive: the region after is entered alike in either mode,
    # and unlike after the "left" primitive
    rules, primitives, _ = fig5
    policies = list(primitives.values())
    visits = np.zeros((3, policies[0].space.n_states))
    occupancy = (visits + 1.0)[None]  # any occupancy: one primitive's mixture is itself

    def payoffs(weights, mode, seed):
        rewards = _payoffs(
            primitives,
            rules,
            iterations=REPLICATES,
            games=GAMES,
            steps=rules.road.region_length,
            seed=np.random.SeedSequence(seed),
            context=Context(1, np.array([weights]), mode, occupancy if mode == "mixture" else None),
        ).rewards
        return _replicates(rewards)

    (switch, switch_se), (mixture, mixture_se) = (
        payoffs([0.0, 0.0, 1.0], "switch", 4),
        payoffs([0.0, 0.0, 1.0], "mixture", 5),
    )
    assert np.all(np.abs(switch - mixture) < Z * np.hypot(switch_se, mixture_se))
    left, left_se = payoffs([1.0, 0.0, 0.0], "mixture", 6)
    assert np.max(np.abs(left - mixture) / np.hypot(left_se, mixture_se)) > 2 * Z


def test_in_context_games_count_only_the_regions_rows(fig5):
    rules, primitives, composition = fig5
    payoffs = _payoffs(
        primitives,
        rules,
        iterations=3,
        games=10,
        steps=5,
        seed=np.random.SeedSequence(8),
        context=Context(3, composition.weights[:3]),
    )
    # 3 iterations x 10 passes x 5 rows per primitive, though each game drove 20 rows
    np.testing.assert_array_equal(payoffs.occupancy.sum(axis=1), 150)


class _Unknown(Nature):
    """The built-in nature under another class: not known to be Markov, so never forked."""


def _forked_and_not(rules, primitives, region, weights, seed, terrain=("fixed",) * 3):
    """The payoffs of ``region`` in context, forked at its entry and driven whole, per nature.

    Nature's three strategies differ as much as they can (no cars, two cars every step,
    the paper's random lane; with ``terrain``, each its terrain strategy), so a game
    started from the state another strategy left would show.
    """
    strategies = [
        (name, ground, p)
        for (name, p), ground in zip(
            (("none", 0.5), ("two_cars", 1.0), ("random_lane", 0.5)), terrain, strict=True
        )
    ]
    return [
        sample_payoffs(
            list(primitives.values()),
            rules,
            [kind(name, ground, p=p) for name, ground, p in strategies],
            iterations=600,
            games=4,
            steps=rules.road.region_length,
            seed=np.random.SeedSequence(seed),
            context=Context(region, weights[:region]),
        )
        for kind in (Nature, _Unknown)
    ]


@pytest.mark.parametrize("region", [1, 3])
def test_forking_the_games_at_a_regions_entry_keeps_their_distribution(fig5, region):
    # the oracle: every primitive's game drives the road before the region itself
    rules, primitives, composition = fig5
    forked, whole = _forked_and_not(rules, primitives, region, composition.weights, 11)
    (mean, se), (whole_mean, whole_se) = _replicates(forked.rewards), _replicates(whole.rewards)
    z = np.abs(mean - whole_mean) / np.hypot(se, whole_se)  # (N, M): 9 comparisons
    assert z.max() < z_bound(9 * 2), (mean, whole_mean)
    # and the strategies are told apart: a swapped strategy would be seen
    assert np.ptp(whole_mean, axis=1).min() > 10 * whole_se.max()


def test_forking_under_terrain_control_carries_the_terrain_over(fig5):
    # nature narrows or holes the regions it enters: the fork copies each game's terrain
    rules = Rules(scenarios.get("fig5"), terrain_control=True)
    _, primitives, composition = fig5
    forked, whole = _forked_and_not(
        rules, primitives, 2, composition.weights, 13, ("fixed", "narrowing", "pothole")
    )
    (mean, se), (whole_mean, whole_se) = _replicates(forked.rewards), _replicates(whole.rewards)
    assert (np.abs(mean - whole_mean) / np.hypot(se, whole_se)).max() < z_bound(9)
    plain, _ = _forked_and_not(Rules(scenarios.get("fig5")), primitives, 2, composition.weights, 13)
    narrowed, plain_mean = mean[:, 1], _replicates(plain.rewards)[0][:, 1]
    assert (plain_mean - narrowed > 10 * se[:, 1]).all()  # narrowing costs every primitive


def test_forked_games_start_a_region_where_one_drive_of_the_road_before_left_them(fig5):
    # all N primitives of a pass start from one arrival (common random numbers): the
    # visits of the region's first row are the same for each primitive, state by state;
    # driven whole, each primitive's game arrives on its own
    rules, primitives, composition = fig5
    forked, whole = _forked_and_not(rules, primitives, 2, composition.weights, 12)
    space = next(iter(primitives.values())).space
    row = np.arange(space.n_states) // (space.horizon + 1) ** space.lanes % space.region_length
    first = forked.occupancy[:, row == 0]
    assert first.sum() == 3 * 600 * 4 * 3  # N x iterations x passes x M arrivals
    np.testing.assert_array_equal(first, np.broadcast_to(first[0], first.shape))
    assert (whole.occupancy[:, row == 0] != whole.occupancy[0, row == 0]).any()


def test_the_paid_steps_in_context_are_those_of_the_isolated_games():
    assert region_passes(5, games=8, steps=25) == 40  # 8 games x 25 steps = 40 passes x 5 rows
    assert region_passes(5, games=4, steps=10) == 8
    assert region_passes(5, games=3, steps=7) == 6  # rounded up to whole passes
    with pytest.raises(ParameterError, match="games and steps must be positive"):
        region_passes(5, games=0, steps=5)


def test_a_context_that_does_not_fit_is_refused(fig5):
    rules, primitives, composition = fig5
    common = dict(iterations=1, games=2, seed=np.random.SeedSequence(0))
    with pytest.raises(ParameterError, match="steps must be 5, not 25"):
        _payoffs(primitives, rules, steps=25, context=Context(1, composition.weights[:1]), **common)
    with pytest.raises(ParameterError, match="needs the weights of the 2 regions before it, not 1"):
        _payoffs(primitives, rules, steps=5, context=Context(2, composition.weights[:1]), **common)
    with pytest.raises(ParameterError, match="context must be one of"):
        _compose(primitives, rules, context="alone")
    with pytest.raises(ParameterError, match="regions must be one of in-context, isolated"):
        Settings(regions="alone")


def test_isolated_and_in_context_compositions_differ_and_each_is_reproducible(fig5):
    rules, primitives, composition = fig5
    np.testing.assert_array_equal(_compose(primitives, rules).weights, composition.weights)
    isolated = _compose(primitives, rules, context="isolated")
    assert not np.allclose(isolated.weights, composition.weights)


# -- a learning nature: the time average -----------------------------------------------

#: The tests' own game (docs/procedure.md): three primitives, two nature strategies.
GAME = np.array([[0.9, 0.3], [0.4, 0.8], [0.2, 0.2]])


def _nash_conv(x: np.ndarray, y: np.ndarray) -> float:
    """Both players' gains from deviating: max_i (G y)_i - min_j (x G)_j (zero sum)."""
    return float((GAME @ y).max() - (x @ GAME).min())


def _regrets(run) -> tuple[float, float]:
    x, y = run.weights[:-1], run.nature_weights[:-1]
    played = np.einsum("ti,ij,tj->", x, GAME, y)
    driver = (GAME @ y.sum(axis=0)).max() - played
    nature = played - (x.sum(axis=0) @ GAME).min()
    return float(driver), float(nature)


def test_a_learning_nature_gives_the_time_average_an_equilibrium():
    averages, lasts = [], []
    for rounds in (1000, 3000, 10000):
        run = compose(
            np.tile(GAME, (rounds, 1, 1)), driver="mw", nature="mw", seed=np.random.SeedSequence(0)
        )
        x, y = run.composite, run.nature_composite
        np.testing.assert_allclose(x, run.weights[:-1].mean(axis=0))
        np.testing.assert_allclose(y, run.nature_weights[:-1].mean(axis=0))
        # the average's NashConv is the players' summed regret per round (zero sum)
        average = _nash_conv(x, y)
        assert average == pytest.approx(sum(_regrets(run)) / rounds, abs=1e-9)
        averages.append(average)
        lasts.append(_nash_conv(run.weights[-1], run.nature_weights[-1]))
    # 0.022, 0.013, 0.010 for the average; the last iterate stays at 0.065, 0.079, 0.062
    np.testing.assert_allclose(averages, [0.0224, 0.0130, 0.0104], atol=5e-4)
    assert averages[0] > averages[1] > averages[2]
    assert min(lasts) > 0.06 and min(lasts) > 5 * averages[-1]


def test_against_a_fixed_nature_the_composite_keeps_the_last_weights():
    run = compose(np.tile(GAME[:, 0], (50, 1)), driver="mw", seed=np.random.SeedSequence(0))
    np.testing.assert_array_equal(run.composite, run.weights[-1])
    assert run.nature_composite is None


def test_a_composition_with_a_learning_nature_keeps_the_time_averages(fig5):
    rules, primitives, _ = fig5
    strategies = {name: (lambda n=name: nature_policy(n)) for name in PAPER_STRATEGIES}
    composition = _compose(
        primitives,
        Rules(scenarios.get("c")),
        iterations=30,
        games=2,
        nature_learner="mw",
        nature_strategies=strategies,
    )
    log = composition.log
    for region in range(2):
        mean = log[log["region"] == region].groupby("primitive", sort=False)["weight"].mean()
        np.testing.assert_allclose(composition.weights[region], mean[list(primitives)].to_numpy())


def test_compose_road_pays_each_region_its_own_in_context_games(fig5):
    # region k's log is Algorithm 2 on sample_payoffs in the context of the regions before,
    # seeded by the region's child seed: recomputed here, it is the log's to the last bit
    rules, primitives, composition = fig5
    seeds = np.random.SeedSequence(0).spawn(rules.road.n_regions)
    for region in (1, 3):
        payoffs = _payoffs(
            primitives,
            rules,
            iterations=40,
            games=region_passes(5, games=4, steps=5),
            steps=5,
            seed=seeds[region],
            context=Context(region, composition.weights[:region]),
        )
        run = compose(payoffs.rewards, driver="mw", seed=seeds[region])
        log = composition.log[composition.log["region"] == region]
        np.testing.assert_array_equal(log["game_value"].to_numpy()[:: len(primitives)], run.values)
        np.testing.assert_array_equal(composition.weights[region], run.composite)
