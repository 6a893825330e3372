"""Nature's exact best response (nature_game.exact.best_response) and ``nature-game exploit``."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ROOT, roads, rollout_z, z_bound

import scenarios
from nature_game import Engine, Road, Rules, exact, nature_policy
from nature_game.base.errors import ParameterError
from nature_game.cli import main
from nature_game.policies.expert import Expert
from nature_game.policies.policy import RandomDriver
from nature_game.policies.tabular import StateSpace, TabularPolicy

GAMMA = 0.9
#: How far an exact value may be from the truth by policy_values' stopping rule (a change
#: below 1e-10: within gamma / (1 - gamma) 1e-10 in V, 0.9e-10 normalised), with room.
EVALUATED = 1e-9


# -- adversaries of the classes, written by hand ----------------------------------------


def _legal(rules: Rules, observation: np.ndarray) -> np.ndarray:
    """The sets of free lanes only (the engine's mask), bool ``(B, n_lane_sets)``."""
    occupied = observation[:, 2:] <= rules.horizon
    return (occupied.astype(int) @ rules.set_lanes().T.astype(int)) == 0


class RandomChoices:
    """Cars with probability ``p`` where a lane is free, in random legal sets drawn per state."""

    def __init__(self, rules: Rules, p: float, seed: int) -> None:
        self.rules, self.p, self.rng = rules, p, np.random.default_rng(seed)

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        legal = _legal(self.rules, observation)
        weight = self.rng.random(legal.shape) * legal
        weight[:, 0] = 0.0
        total = weight.sum(axis=1, keepdims=True)
        out = np.divide(self.p * weight, total, out=np.zeros_like(weight), where=total > 0)
        out[:, 0] = 1.0 - out.sum(axis=1)
        return out


class Aimed:
    """docs/nature_agents.md's aimed nature, with probability ``p``: the driver's lane, and
    the lane beside it paved at the spawn row (left first) where two cars may come."""

    def __init__(self, rules: Rules, p: float) -> None:
        self.rules, self.p = rules, p
        lanes = rules.lanes
        self.cars = np.array(
            [
                [rules.action_of({a, b} if rules.max_spawn >= 2 else {a}) for b in range(lanes)]
                for a in range(lanes)
            ]
        )

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        rules = self.rules
        legal = _legal(rules, observation)
        games, row, lane = np.arange(len(observation)), observation[:, 0], observation[:, 1]
        paved = rules.road.paved[rules.spawn_row(row)]
        left, right = np.maximum(lane - 1, 0), np.minimum(lane + 1, rules.lanes - 1)
        left_ok = paved[games, left] & (left != lane)
        right_ok = paved[games, right] & (right != lane)
        beside = np.where(left_ok, left, np.where(right_ok, right, lane))
        both, one = self.cars[lane, beside], self.cars[lane, lane]
        aim = np.where(legal[games, both], both, np.where(legal[games, one], one, 0))
        out = np.zeros(legal.shape)
        out[games, aim] += self.p
        out[:, 0] += 1 - self.p
        return out


class RegionTables:
    """A driver acting from one table per region, reading its row in ``info``: the form of a
    composite in mixture mode (each region's state-weighted mixture of the primitives)."""

    def __init__(self, tables: np.ndarray, space: StateSpace) -> None:
        self.tables, self.space = tables, space

    def probabilities(self, observation: np.ndarray, info) -> np.ndarray:
        region = np.asarray(info["row"]) // self.space.region_length
        return self.tables[region, self.space.index(observation)]


def _drivers(rules: Rules, seed: int) -> dict[str, object]:
    """The random driver, the expert, a random table and random tables region by region."""
    space = StateSpace.of(rules)
    rng = np.random.default_rng(seed)
    regions = rules.road.n_regions
    return {
        "random": RandomDriver(),
        "expert": Expert(),
        "table": TabularPolicy(rng.dirichlet(np.ones(3), space.n_states), space),
        "regions": RegionTables(rng.dirichlet(np.ones(3), (regions, space.n_states)), space),
    }


def _value(rules: Rules, nature, driver, p: float = 0.5) -> float:
    return exact.normalised_value(exact.build_model(rules, nature, p=p), driver, gamma=GAMMA)


# -- no nature of the class does better -----------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    road=roads(max_lanes=4, max_regions=2, region_lengths=(1, 2)),
    horizon=st.integers(1, 3),
    budget=st.sampled_from([0.3, 0.5, 1.0]),
    driver=st.sampled_from(["random", "expert", "table", "regions"]),
    seed=st.integers(0, 2**16),
)
def test_no_nature_of_the_class_is_harsher_than_the_best_response(
    road, horizon, budget, driver, seed
):
    """Guards the optimisation itself (a max for a min, the budget misweighed, a set missed).

    Every built-in car strategy at ``p <= budget``, random legal choices at the same ``p``
    and the aimed nature are in the class, so none may leave the driver less than the
    response does (beyond its residual).
    """
    rules = Rules(road, horizon=horizon)
    player = _drivers(rules, seed)[driver]
    response = exact.best_response_nature(rules, player, budget=budget, gamma=GAMMA)
    assert 0 <= response.residual <= 1e-6
    # the iteration's own values are those of the policy it returns, within the residual
    iterated = (1 - GAMMA) * response.model.start() @ response.values
    assert abs(iterated - response.value) <= response.residual + EVALUATED
    others = {
        name: _value(rules, name, player, p)
        for name in ("random_lane", "random_paved_lane", "two_cars", "mixture", "none")
        for p in {budget, budget / 2}
    }
    others["random choices"] = _value(rules, RandomChoices(rules, budget, seed), player)
    others["aimed"] = _value(rules, Aimed(rules, budget), player)
    for name, value in others.items():
        assert response.value <= value + response.residual + EVALUATED, name


@pytest.mark.parametrize(("road", "horizon"), [("R1", 3), ("R3", 3), ("fig4", 2)])
@pytest.mark.parametrize("driver", ["random", "expert"])
def test_the_best_response_beats_the_paper_and_the_aimed_nature_on_built_in_roads(
    road, horizon, driver
):
    """Guards the same on the project's roads, where the aimed nature is a real adversary.

    The expert loses much more to the response than to the paper's nature: it was written
    against cars that come at random, not at it.
    """
    rules = Rules(scenarios.get(road), horizon=horizon)
    player = {"random": RandomDriver(), "expert": Expert()}[driver]
    for budget in (0.5, 1.0):
        response = exact.best_response_nature(rules, player, budget=budget, gamma=GAMMA)
        for nature in ("mixture", "two_cars", Aimed(rules, budget)):
            slack = response.residual + EVALUATED
            assert response.value <= _value(rules, nature, player, budget) + slack
    found = exact.exploitability(rules, player, budget=0.5, gamma=GAMMA)
    assert found.exploitability > (0.01 if driver == "expert" else 0.005)


@settings(max_examples=15, deadline=None)
@given(
    road=roads(max_lanes=4, max_regions=2, region_lengths=(1, 2)),
    horizon=st.integers(1, 3),
    budgets=st.lists(st.sampled_from([0.0, 0.2, 0.5, 0.8, 1.0]), min_size=2, max_size=2),
    seed=st.integers(0, 2**16),
)
def test_a_larger_budget_is_at_least_as_harsh(road, horizon, budgets, seed):
    """Guards the nesting of the classes: budget 1 is at least as harsh as 0.5, and so on."""
    low, high = sorted(budgets)
    rules = Rules(road, horizon=horizon)
    player = _drivers(rules, seed)["table"]
    weak = exact.best_response_nature(rules, player, budget=low, gamma=GAMMA)
    strong = exact.best_response_nature(rules, player, budget=high, gamma=GAMMA)
    assert strong.value <= weak.value + strong.residual + EVALUATED


def test_budget_zero_is_no_car():
    rules = Rules(scenarios.get("R1"), horizon=2)
    response = exact.best_response_nature(rules, RandomDriver(), budget=0.0)
    assert response.value == pytest.approx(_value(rules, "none", RandomDriver()), abs=1e-9)


# -- by hand ---------------------------------------------------------------------------------


@pytest.mark.parametrize("budget", [1.0, 0.5, 0.2])
def test_the_response_to_a_driver_that_stays_worked_out_by_hand(budget):
    r"""``###``, one row, H = 2, a driver that always stays (it ignores the cars).

    Only the driver's lane matters, and a car there is all nature can do to it, so the
    response spawns in it whenever it is free. A car spawned at step t is at distance 2
    after it, at 1 after step t + 1 (its lane is not free then: it still holds the car),
    and hits the driver at step t + 2 (reward -1); the lane is free again at t + 3.

    With budget 1 the hits come at t = 2, 5, 8, ...: V = -gamma^2 / (1 - gamma^3), and the
    normalised value is -(1 - gamma) gamma^2 / (1 - gamma^3) = -0.2989 at gamma = 0.9.

    With budget p, let F be the expected discounted hits from a step where the lane is free:
    F = p (gamma^2 + gamma^3 F) + (1 - p) gamma F, so F = p gamma^2 / (1 - p gamma^3 -
    (1 - p) gamma), and the value is -(1 - gamma) F (-0.2183 at p = 0.5).
    """
    rules = Rules(Road.from_text("###", region_length=1), horizon=2)
    g, p = GAMMA, budget
    expected = -(1 - g) * p * g**2 / (1 - p * g**3 - (1 - p) * g)
    if p == 1:
        assert expected == pytest.approx(-(1 - g) * g**2 / (1 - g**3))
    stay_space = StateSpace.of(rules)
    stay = TabularPolicy(np.tile([0.0, 1.0, 0.0], (stay_space.n_states, 1)), stay_space)
    response = exact.best_response_nature(rules, stay, budget=p, gamma=g)
    assert response.value == pytest.approx(expected, abs=1e-9)
    assert response.residual <= 1e-6
    # as a full-state table over the response's model: the same
    table = exact.greedy_table(np.ones(response.model.n_states, dtype=int))
    assert exact.best_response_nature(rules, table, budget=p).value == pytest.approx(expected)
    # where the lane is free it aims at the driver's lane (alone: a second car is no use)
    none = rules.no_car
    for lane in range(3):
        start = response.model.index([0], [lane], [[none] * 3])[0]
        assert rules.lane_sets[response.choice[start]] == (lane,)


# -- it plays as it was solved -----------------------------------------------------------------


@pytest.mark.parametrize(("road", "horizon"), [("R3", 3), ("fig4", 2)])
@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_the_value_is_that_of_rollouts_in_the_batched_engine(road, horizon, budget):
    """Guards the agent against its own model: act_batch must play spawn_probabilities.

    4,000 games of 150 steps (gamma^150 < 2e-7: the truncation is far below the error)
    of the expert against the response agent; the mean normalised discounted return is
    within ``z_bound(4)`` standard errors of the exact value, on one region and on four.
    """
    rules = Rules(scenarios.get(road), horizon=horizon)
    response = exact.best_response_nature(rules, Expert(), budget=budget)
    assert abs(rollout_z(rules, response, Expert(), response.value, gamma=GAMMA)) < z_bound(4)


def test_the_response_keeps_to_the_engines_mask():
    """Guards the legal sets: the model's successors are -1 exactly where the engine's mask is 0."""
    rules = Rules(scenarios.get("R1"), horizon=2)
    model = exact.build_model(rules, exact.AnySpawnSet(rules))
    states = np.arange(0, model.n_states, 7)
    observation = model.nature_observations()[states]
    engine = Engine(rules, batch_size=len(states))
    engine.set_state(row=observation[:, 0], lane=observation[:, 1], distance=observation[:, 2:])
    config = states % model.n_configs
    np.testing.assert_array_equal(model.successors()[config] >= 0, engine.nature_mask())


def test_the_response_is_a_nature_that_plays_in_the_environment():
    """By the entry-point name, with its driver given; refused without one, in one line."""
    import nature_game

    env = nature_game.env(road="R1", max_steps=30)
    env.reset(seed=0)
    nature = nature_policy("best_response", seed=1)
    with pytest.raises(ParameterError, match="answers one driver: give it as driver="):
        nature.bind(env.unwrapped.rules)
    nature.driver = "expert"
    nature.bind(env.unwrapped.rules)
    for agent in env.agent_iter():
        observation, _, term, trunc, _ = env.last()
        if term or trunc:
            env.step(None)
        elif agent == "nature_0":
            env.step(nature.act(observation))
        else:
            env.step(1)
    frame = nature_game.rollout(
        "expert", exact.BestResponseNature("expert", budget=0.5), "R1", games=4, steps=20
    )
    assert len(frame) == 4


def test_refusals():
    rules = Rules(scenarios.get("R1"), horizon=2)
    with pytest.raises(ParameterError, match=r"gamma in \[0, 1\), not 1.0"):
        exact.best_response_nature(rules, RandomDriver(), gamma=1.0)
    with pytest.raises(ParameterError, match="budget"):
        exact.best_response_nature(rules, RandomDriver(), budget=1.5)
    with pytest.raises(ParameterError, match="terrain control off"):
        exact.best_response_nature(Rules(scenarios.get("R1"), terrain_control=True), "random")
    with pytest.raises(exact.ModelTooLargeError, match="against AnySpawnSet"):
        exact.best_response_nature(Rules(scenarios.get("fig4")), "random", max_states=1000)


# -- the command ---------------------------------------------------------------------------------


def test_exploit_prints_the_exploitability_as_json(tmp_path, capsys):
    road = tmp_path / "small.road"
    road.write_text("#.#\n###\n#.#\n.##\n###\n")
    assert main(["exploit", str(road), "--driver", "expert", "--budget", "0.5"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert list(printed) == [
        "road",
        "driver",
        "budget",
        "gamma",
        "value_reference",
        "value_best_response",
        "exploitability",
        "residual",
    ]
    rules = Rules(scenarios.resolve(str(road)))
    found = exact.exploitability(rules, Expert(), budget=0.5)
    assert printed == {"road": str(road), "driver": "expert", **found.as_dict()}
    assert printed["exploitability"] == pytest.approx(
        printed["value_reference"] - printed["value_best_response"]
    )
    assert printed["value_reference"] == pytest.approx(_value(rules, "mixture", Expert()))
    assert printed["exploitability"] > 0.01


def test_exploit_refuses_in_one_line(tmp_path, capsys):
    wide = tmp_path / "wide.road"
    wide.write_text(("#" * 9 + "\n") * 5)
    not_a_policy = tmp_path / "policy.npz"
    not_a_policy.write_text("no policy")
    for argv, message in [
        ([str(wide), "--driver", "random"], "states (at most about"),
        (["R1", "--driver", str(not_a_policy)], "not a nature-game policy file"),
        (["R1", "--driver", "expert", "--gamma", "1"], "gamma in [0, 1)"),
        (["R1", "--driver", "expert", "--budget", "1.5"], "argument --budget: must be"),
    ]:
        try:
            status = main(["exploit", *argv])
        except SystemExit as exit_:  # argparse's refusals
            status = exit_.code
        assert status == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err


def test_the_docs_example_and_its_numbers():
    """docs/exact.md's example runs, gives the numbers it shows, and its JSON is the command's."""
    doc = (ROOT / "docs" / "exact.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", doc, re.S) if "exploitability(" in b)
    scope: dict[str, object] = {}
    exec(block, scope)
    nature, found = scope["nature"], scope["found"]
    assert round(nature.value, 4) == -0.1733 and nature.residual < 1e-6
    assert (round(found.value_reference, 4), round(found.exploitability, 4)) == (-0.1424, 0.0309)
    shown = re.search(
        r"\$ nature-game exploit R3 --driver expert --budget 0.5\n(\{.*?\n\})", doc, re.S
    )
    assert json.loads(shown.group(1)) == {"road": "R3", "driver": "expert", **found.as_dict()}


def test_a_new_driver_is_answered_afresh_when_bound_again():
    """Guards the cache of the response: it is kept for the same game and driver only."""
    rules = Rules(scenarios.get("R1"), horizon=2)
    nature = exact.BestResponseNature("random", budget=0.5)
    choice = nature.bind(rules).choice
    assert nature.bind(rules).choice is choice  # the same game and driver: kept
    nature.driver = "expert"
    nature.bind(rules)
    assert nature.value == pytest.approx(
        exact.best_response_nature(rules, "expert", budget=0.5).value
    )
    assert nature.value != pytest.approx(
        exact.best_response_nature(rules, "random", budget=0.5).value
    )
