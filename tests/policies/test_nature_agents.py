"""docs/nature_agents.md's examples run as documented: in the env, composition, the meta-game."""

from __future__ import annotations

import re
import shlex

import numpy as np
import pandas as pd
import pytest
from support import ROOT

import agents
import nature_game
import scenarios
from nature_game import ParameterError, Rules, UnknownNameError, nature_policy, rollout
from nature_game.base.plugins import PluginError
from nature_game.cli import main
from nature_game.learning.composition import compose, compose_road
from nature_game.policies.metagame import estimate
from nature_game.policies.tabular import StateSpace, TabularPolicy

DOC = ROOT / "docs" / "nature_agents.md"


def code_blocks(language: str = "python") -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text(), re.S)


def marked_block(name: str, language: str) -> str:
    """The code block the doc marks ``<!-- tested: NAME -->``."""
    found = re.search(rf"<!-- tested: {name} -->\n```{language}\n(.*?)```", DOC.read_text(), re.S)
    assert found, f"docs/nature_agents.md has no block marked 'tested: {name}'"
    return found[1]


@pytest.fixture
def modules(tmp_path, monkeypatch):
    """The doc's two modules, saved as the doc says, importable."""
    blocks = code_blocks()
    aimed = next(b for b in blocks if "class AimedNature" in b)
    spiteful = next(b for b in blocks if "class Spiteful" in b)
    terrain = next(b for b in blocks if "class PotholeAhead" in b)
    (tmp_path / "aimed_nature.py").write_text(aimed)
    (tmp_path / "my_learners.py").write_text(spiteful)
    (tmp_path / "terrain_nature.py").write_text(terrain)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_the_aimed_nature_aims_at_the_driver_in_the_aec_env(modules):
    env = nature_game.env(road="R3", max_steps=400)
    env.reset(seed=0)
    nature = nature_policy("aimed_nature:AimedNature", seed=1).bind(env.unwrapped.rules)
    free_steps = fired = 0
    for agent in env.agent_iter():
        observation, _, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
            continue
        if agent == "nature_0":
            lane = int(observation["observation"][1])
            free = observation["observation"][2 + lane] == 6
            env.step(nature.act(observation))
        else:
            env.step(1)
            spawned = env.infos["nature_0"]["spawned"]
            # the driver's lane whenever it is free, and at most the lane beside it
            assert all(abs(other - lane) <= 1 for other in spawned)
            free_steps += free
            fired += lane in spawned
            assert lane in spawned or not free
    assert free_steps > 50 and fired == free_steps


@pytest.mark.parametrize(
    ("road", "aimed_value", "paper_value"),
    [("R3", -0.207, -0.186), ("R1", -0.045, -0.039), ("fig4", -0.071, -0.055)],
)
def test_the_aimed_nature_costs_the_expert_what_the_doc_says(
    modules, road, aimed_value, paper_value
):
    from aimed_nature import AimedNature

    aimed = rollout("expert", AimedNature(), road, games=1024, steps=500, seed=0)
    paper = rollout("expert", "mixture", road, games=1024, steps=500, seed=0)
    per_step = {k: f["reward"].sum() / f["steps"].sum() for k, f in (("a", aimed), ("p", paper))}
    assert per_step["a"] == pytest.approx(aimed_value, abs=5e-4)
    assert per_step["p"] == pytest.approx(paper_value, abs=5e-4)


def test_the_aimed_nature_in_the_meta_game(modules):
    rules = Rules(scenarios.get("R3"))
    natures = {
        name: nature_policy(name) for name in ("none", "mixture", "aimed_nature:AimedNature")
    }
    game = estimate({"expert": nature_game.Expert()}, natures, rules, games=64, steps=200, seed=0)
    none, mixture, aimed = game.row_payoffs[0]
    assert aimed < mixture < none


def test_the_aimed_nature_in_composition(modules):
    rules = Rules(scenarios.get("fig4"))
    space = StateSpace.of(rules)
    primitives = {"uniform": TabularPolicy.uniform(space), "stay": _stay(space)}
    runs = {}
    for label, maker in (
        ("aimed", lambda: nature_policy("aimed_nature:AimedNature")),
        ("paper", lambda: nature_policy("mixture")),
    ):
        runs[label] = compose_road(
            primitives,
            rules,
            maker,
            road="fig4",
            iterations=50,
            games=4,
            steps=10,
            seed=np.random.SeedSequence(0),
        )
    for composition in runs.values():
        np.testing.assert_allclose(composition.weights.sum(axis=1), 1)
    assert runs["aimed"].log["game_value"].mean() < runs["paper"].log["game_value"].mean()


def _stay(space):
    table = np.zeros((space.n_states, 3))
    table[:, 1] = 1.0
    return TabularPolicy(table, space)


def test_the_command_line_takes_the_aimed_nature(modules, capsys):
    assert main(["play", "R3", "--nature", "aimed_nature:AimedNature", "--steps", "10"]) == 0
    assert "step 10" in capsys.readouterr().out


def test_the_documented_learner_plays_nature_in_composition(modules):
    rewards = np.repeat(np.array([[0.9, 0.3], [0.4, 0.8]])[None], 500, axis=0)
    run = compose(
        rewards,
        driver="regret_matching",
        nature="my_learners:Spiteful",
        seed=np.random.SeedSequence(0),
    )
    assert run.nature_weights.shape == (501, 2)
    # Spiteful plays its last best strategy with probability 0.95 (eps 0.1 over 2)
    assert np.isclose(run.nature_weights[1:].max(axis=1), 0.95).all()
    assert "spiteful" in agents.learner("my_learners:Spiteful").name


def test_an_installed_plugin_is_found_by_its_name(modules, tmp_path):
    info = tmp_path / "aimed_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: aimed-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[nature_game.natures]\naimed = aimed_nature:AimedNature\n"
    )
    assert type(nature_policy("aimed")).__name__ == "AimedNature"


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("no_such_module:Nature", "cannot import module 'no_such_module'"),
        ("aimed_nature:Missing", "module 'aimed_nature' has no 'Missing'"),
        ("aimed_nature:np", "is not a policy"),
        ("nature_game:RandomDriver", "breaks the protocol: it acts for 'driver_0', not 'nature_0'"),
    ],
)
def test_bad_plugins_are_refused_naming_them(modules, spec, words):
    with pytest.raises(PluginError, match=re.escape(words)):
        nature_policy(spec)


def test_a_bad_learner_plugin_is_refused(modules, capsys):
    with pytest.raises(PluginError, match="is not a learner"):
        agents.learner("aimed_nature:AimedNature")
    assert (
        main(
            [
                "compose",
                "fig4",
                "--primitives",
                "nowhere",
                "--nature-learner",
                "no_module:L",
                "--quick",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "cannot import module 'no_module'" in capsys.readouterr().err


# -- keyword arguments, tournaments, terrain control (issue 15) -------------------------------


def test_a_nature_spec_takes_keyword_arguments(modules):
    aimed = nature_policy("aimed_nature:AimedNature(p=0.25)", seed=3)
    assert type(aimed).__name__ == "AimedNature" and aimed.p == 0.25 and aimed.seed == 3
    assert nature_policy("two_cars(p=1.0)").cars.p == 1.0
    assert nature_policy("mixture(terrain='pothole')").terrain.name == "pothole"
    assert nature_policy("two_cars(p=1.0)", p=0.5).cars.p == 1.0  # 0.5 is the default
    assert main(["play", "R3", "--nature", "aimed_nature:AimedNature(p=0.5)", "--steps", "5"]) == 0


@pytest.mark.parametrize(
    ("spec", "error", "words"),
    [
        ("aimed_nature:AimedNature(q=1)", ParameterError, "AimedNature takes p, seed; not q"),
        ("random_lane(x=1)", ParameterError, "the built-in natures take p, terrain; not x"),
        ("aimed_nature:AimedNature(p=", ParameterError, "write a nature as name or name(key"),
        ("aimed_nature:AimedNature(p=x)", ParameterError, "p must be a Python literal"),
        ("aimed_nature:np(p=1)", PluginError, "is not a policy"),
        ("storm(p=1)", UnknownNameError, "unknown nature strategy 'storm'"),
        ("two_cars(p=1.0)", ParameterError, "sets p=1.0, and p=0.8 is given beside it"),
    ],
)
def test_a_bad_nature_spec_is_refused_in_one_line(modules, capsys, spec, error, words):
    with pytest.raises(error, match=re.escape(words)) as caught:
        nature_policy(spec, p=0.8 if spec == "two_cars(p=1.0)" else None)
    assert "\n" not in str(caught.value)
    assert main(["play", "R3", "--nature", spec, "--p", "0.8", "--steps", "5"]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_a_user_nature_whose_constructor_raises_is_refused_naming_it(modules, tmp_path):
    (tmp_path / "fragile.py").write_text(
        "from nature_game import NATURE, Policy\n\n\n"
        "class Fragile(Policy):\n    agent = NATURE\n\n"
        "    def __init__(self, *, k=1, seed=None):\n        raise ZeroDivisionError('k')\n\n"
        "    def act_batch(self, observation, info):\n        return 0\n"
    )
    with pytest.raises(PluginError, match=r"^fragile:Fragile\(k=2\) cannot be made: ZeroDiv"):
        nature_policy("fragile:Fragile(k=2)")


def test_the_documented_tournament_runs_with_a_user_nature_beside_learners(modules, tmp_path):
    words = shlex.split(marked_block("tournament", "sh").replace("\\\n", " "))
    assert words[:2] == ["nature-game", "tournament"]
    assert "hedge,aimed_nature:AimedNature(p=0.5)" in words
    out = tmp_path / "aimed"
    words[words.index("--out") + 1] = str(out)
    assert main([*words[1:], "--no-progress"]) == 0
    summary = pd.read_parquet(out / "summary.parquet")
    assert set(summary["nature"]) == {"hedge", "aimed_nature:AimedNature(p=0.5)"}
    games = pd.read_parquet(out / "games.parquet")
    assert "aimed_nature:AimedNature(p=0.5)" in set(games["col"])


def test_the_terrain_examples_run_as_documented(modules):
    from aimed_nature import AimedNature
    from terrain_nature import PotholeAhead

    names = {}
    exec(marked_block("terrain", "python"), names)  # the doc's block, as it stands
    per_step = {k: names[k]["reward"].sum() / names[k]["steps"].sum() for k in ("dug", "flat")}
    assert per_step["dug"] == pytest.approx(-0.235, abs=5e-4)
    assert per_step["flat"] == pytest.approx(-0.064, abs=5e-4)
    aimed = names["aimed"]
    assert aimed["reward"].sum() / aimed["steps"].sum() == pytest.approx(-0.205, abs=5e-4)
    assert names["dug"]["collisions"].sum() == 0
    # the aimed nature plays a game with terrain control (its mask a pair) and one without
    for terrain_control in (True, False):
        env = nature_game.env(road="R3", terrain_control=terrain_control, max_steps=50)
        env.reset(seed=0)
        nature = AimedNature(seed=1).bind(env.unwrapped.rules)
        for agent in env.agent_iter():
            observation, _, term, trunc, info = env.last()
            if term or trunc:
                env.step(None)
            else:
                env.step(nature.act(observation) if agent == "nature_0" else 1)
    # the pothole nature digs where the driver is about to enter a region, and only there
    env = nature_game.env(road="R3", terrain_control=True, max_steps=60)
    env.reset(seed=0)
    nature = PotholeAhead(row=1, seed=1).bind(env.unwrapped.rules)
    dug = 0
    for agent in env.agent_iter():
        observation, _, term, trunc, info = env.last()
        if term or trunc:
            env.step(None)
        elif agent == "nature_0":
            spawn, terrain = nature.act(observation)
            entering = observation["action_mask"][1][1:].any()
            lane = int(observation["observation"][1])
            rules = env.unwrapped.rules
            assert spawn == 0 and terrain == (rules.terrain.pothole(1, lane) if entering else 0)
            dug += entering
            env.step((spawn, terrain))
        else:
            env.step(1)
    assert dug > 0
    with pytest.raises(ParameterError, match="needs terrain_control=True"):
        nature_policy("terrain_nature:PotholeAhead(row=1)").bind(Rules(scenarios.get("R3")))
    play = ["play", "R3", "--nature", "terrain_nature:PotholeAhead(row=1)", "--steps", "5"]
    assert main(play) == 2
    assert main([*play, "--terrain-control"]) == 0
