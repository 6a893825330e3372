"""Nature's strategy sets in the game against nature: car strategies with terrain strategies."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from support import z_bound

import scenarios
from nature_game import Engine, ParameterError, Rules, UnknownNameError
from nature_game.cli import main
from nature_game.policies.nature import (
    PAPER_STRATEGIES,
    FixedTerrain,
    Narrowing,
    Nature,
    Pothole,
    TerrainMixture,
    strategy_set,
    terrain_of,
)


def test_the_paper_set_keeps_its_car_only_names():
    strategies = strategy_set()
    assert list(strategies) == list(PAPER_STRATEGIES)
    nature = strategies["two_cars"]()
    assert nature.cars.name == "two_cars" and type(nature.terrain) is FixedTerrain


def test_a_set_with_terrain_is_every_car_strategy_with_every_terrain():
    strategies = strategy_set(["random_lane", "two_cars"], ["fixed", "narrowing", "pothole"])
    assert list(strategies) == [
        "random_lane+fixed",
        "random_lane+narrowing",
        "random_lane+pothole",
        "two_cars+fixed",
        "two_cars+narrowing",
        "two_cars+pothole",
    ]
    made = strategies["two_cars+pothole"]()
    assert made.cars.name == "two_cars" and type(made.terrain) is Pothole
    assert made is not strategies["two_cars+pothole"]()  # a fresh policy each time


@pytest.mark.parametrize(
    ("cars", "terrain", "message"),
    [
        ([], ["fixed"], "nature's car strategies are empty"),
        (["two_cars"], [], "nature's terrain strategies are empty"),
        (["two_cars", "two_cars"], ["fixed"], "repeat a name: two_cars, two_cars"),
        (["two_cars"], ["flood"], "unknown terrain strategy 'flood'"),
        (["storm"], ["fixed"], "unknown car strategy 'storm'"),
    ],
)
def test_a_bad_set_is_refused_in_one_line(cars, terrain, message):
    with pytest.raises((ParameterError, UnknownNameError), match=message):
        strategy_set(cars, terrain)


def test_terrain_of_one_name_is_that_strategy_and_of_several_their_mixture():
    assert type(terrain_of(["narrowing"])) is Narrowing
    mixed = terrain_of(["fixed", "narrowing"])
    assert type(mixed) is TerrainMixture
    assert [type(c) for c in mixed.components] == [FixedTerrain, Narrowing]
    with pytest.raises(ParameterError, match="terrain strategies are empty"):
        terrain_of([])


def test_a_terrain_mixture_picks_each_component_uniformly_and_only_at_entry():
    rules = Rules(scenarios.get("fig4"), terrain_control=True)
    catalogue = rules.terrain
    entering = np.arange(60_000) % 3 > 0  # a third of the games not entering
    choice = TerrainMixture([FixedTerrain(), Narrowing()]).choose(
        entering, catalogue, np.random.default_rng(0)
    )
    assert (choice[~entering] == 0).all()
    narrowed = (choice[entering] == catalogue.narrowing).mean()
    n = entering.sum()
    assert abs(narrowed - 0.5) < z_bound(1) * np.sqrt(0.25 / n)
    assert set(choice[entering].tolist()) == {0, catalogue.narrowing}


def test_a_terrain_mixture_plays_in_the_engine_under_terrain_control():
    rules = Rules(scenarios.get("fig4"), terrain_control=True)
    engine = Engine(rules, batch_size=32)
    engine.reset(seed=0)
    nature = Nature("random_lane", TerrainMixture(), seed=1).bind(rules)
    seen = set()
    for _ in range(20):
        action = nature.act(engine.nature_view())
        seen |= set(action[engine.entering_region(), 1].tolist())
        engine.step(action, np.ones(32, dtype=np.int64))
    assert rules.terrain.narrowing in seen and len(seen) > 3  # narrowings and potholes


def test_a_terrain_mixture_refuses_what_is_not_a_terrain_strategy():
    with pytest.raises(ParameterError, match="at least one component"):
        TerrainMixture([])
    with pytest.raises(ParameterError, match="must be terrain strategies"):
        TerrainMixture(["pothole"])


@pytest.mark.parametrize(
    ("nature", "markov"),
    [
        (Nature("mixture"), True),
        (Nature("two_cars", "pothole"), True),
        (Nature("random_lane", TerrainMixture()), True),
        (type("Sub", (Nature,), {})("mixture"), False),  # a subclass may keep a memory
        (Nature("random_lane", TerrainMixture([Pothole(), type("T", (Pothole,), {})()])), False),
    ],
)
def test_only_natures_known_to_be_markov_say_so(nature, markov):
    # the in-context composition forks games at a region's entry for Markov natures only
    assert nature.markov is markov


def test_the_meta_game_with_terrain_has_a_column_per_pair(tmp_path, capsys):
    out = tmp_path / "game.csv"
    command = ["metagame", "R3", "--natures", "random_lane,two_cars", "--games", "64"]
    terrain = ["--nature-terrain", "fixed,narrowing", "--steps", "40", "--out", str(out)]
    assert main([*command, *terrain]) == 0
    game = pd.read_csv(out, index_col=0)
    assert list(game.columns) == [
        "random_lane+fixed",
        "random_lane+narrowing",
        "two_cars+fixed",
        "two_cars+narrowing",
    ]
    # narrowing the road costs the expert: the terrain really is in the game
    assert game.loc["expert", "random_lane+narrowing"] < game.loc["expert", "random_lane+fixed"]
    capsys.readouterr()
    assert main(["metagame", "R3", "--natures", "mymod:X", "--nature-terrain", "fixed"]) == 2
    assert "--nature-terrain pairs the built-in car strategies" in capsys.readouterr().err
