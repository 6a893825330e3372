"""docs/nature_agents.md's examples run as documented: in the env, composition, the meta-game."""

from __future__ import annotations

import re

import numpy as np
import pytest
from support import ROOT

import agents
import nature_game
import scenarios
from nature_game import Rules, nature_policy, rollout
from nature_game.base.plugins import PluginError
from nature_game.cli import main
from nature_game.learning.composition import compose, compose_road
from nature_game.policies.metagame import estimate
from nature_game.policies.tabular import StateSpace, TabularPolicy

DOC = ROOT / "docs" / "nature_agents.md"


def code_blocks(language: str = "python") -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text(), re.S)


@pytest.fixture
def modules(tmp_path, monkeypatch):
    """The doc's two modules, saved as the doc says, importable."""
    blocks = code_blocks()
    aimed = next(b for b in blocks if "class AimedNature" in b)
    spiteful = next(b for b in blocks if "class Spiteful" in b)
    (tmp_path / "aimed_nature.py").write_text(aimed)
    (tmp_path / "my_learners.py").write_text(spiteful)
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
