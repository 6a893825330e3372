"""Per-step natures as tournament entrants, and payoff files whose labels name strategies back.

Issue 15: ``--natures hedge,mymod:Blocker`` on ``--road R3`` failed with "is not a learner",
a ``metagame --out`` file's header ``mymod:Blocker`` was imported as a learner when named
as an entrant, and ``col_3`` was refused for a labelled file without saying its labels.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from analysis.tournaments.spec import GameSource, Tournament, TournamentError, parse_entrant
from nature_game import exact
from nature_game.base.errors import NatureGameError
from nature_game.cli import main
from nature_game.policies.nature import CAR_STRATEGIES, nature_policy
from nature_game.policies.rollout import driver_policy

BLOCKER = '''
import numpy as np

from nature_game import NATURE, Policy


class Blocker(Policy):
    """With probability p, a car in the driver's lane when it is free."""

    agent = NATURE

    def __init__(self, *, p: float = 1.0, seed=None):
        super().__init__(seed=seed)
        self.p = p

    def _bind(self, rules):
        self.one = np.array([rules.action_of({lane}) for lane in range(rules.lanes)])

    def act_batch(self, observation, info):
        lane = observation["observation"][:, 1]
        games = np.arange(len(lane))
        action = self.one[lane]
        allowed = observation["action_mask"][games, action] == 1
        return np.where(allowed & (self.rng.random(len(lane)) < self.p), action, 0)
'''


@pytest.fixture
def blocker(tmp_path, monkeypatch):
    """A user's per-step nature with a keyword argument, importable as ``blocker:Blocker``."""
    (tmp_path / "blocker.py").write_text(BLOCKER)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def road_tournament(natures, kind="metagame", metagame=None, **changes) -> Tournament:
    scenario = GameSource(kind, "R1", games=16, steps=30, metagame=metagame)
    settings = dict(
        drivers=("hedge", "expert"),
        natures=natures,
        scenarios=(scenario,),
        iterations=20,
        seeds=1,
    )
    settings.update(changes)
    return Tournament(**settings)


def test_a_per_step_nature_entrant_is_a_column_of_the_road_meta_game(blocker):
    natures = ("hedge", "blocker:Blocker(p=0.5)", "two_cars(p=1.0)", "none")
    tournament = road_tournament(natures)
    assert tournament.nature_policies() == ("blocker:Blocker(p=0.5)", "two_cars(p=1.0)")
    (ready,) = tournament.prepare()
    game = ready.game
    assert game.col_names == (*CAR_STRATEGIES, "blocker:Blocker(p=0.5)", "two_cars(p=1.0)")
    expert = game.row_names.index("expert")
    row = dict(zip(game.col_names, game.row_payoffs[expert], strict=True))
    assert max(row["two_cars(p=1.0)"], row["blocker:Blocker(p=0.5)"]) < row["none"]
    # the entrant plays its own column every round, as a fixed strategy
    made = parse_entrant("blocker:Blocker(p=0.5)").make(game.col_names, "nature")
    made.reset(game.shape[1])
    np.testing.assert_array_equal(made.strategy(), np.eye(game.shape[1])[5])


def test_a_per_step_nature_plays_in_the_environment(blocker):
    tournament = road_tournament(("hedge", "blocker:Blocker(p=0.5)"), kind="env")
    (ready,) = tournament.prepare()
    assert "blocker:Blocker(p=0.5)" in ready.natures
    rounds = ready.rounds(0, 3)
    assert rounds.shape == (3, 2, len(CAR_STRATEGIES) + 1)


def test_a_per_step_nature_on_an_exact_scenario_uses_its_model_or_is_refused(blocker):
    (ready,) = road_tournament(("hedge", "two_cars(p=1.0)"), metagame="exact").prepare()
    rules = GameSource("metagame", "R1").rules()
    expected = exact.meta_game(
        {"expert": driver_policy("expert")},
        {"two_cars(p=1.0)": nature_policy("two_cars", p=1.0)},
        rules,
        steps=30,
    )
    column = ready.game.col_names.index("two_cars(p=1.0)")
    row = ready.game.row_names.index("expert")
    assert ready.game.row_payoffs[row, column] == pytest.approx(
        expected.row_payoffs[0, 0], abs=1e-12
    )
    with pytest.raises(TournamentError) as caught:
        road_tournament(("hedge", "blocker:Blocker"), metagame="exact").prepare()
    message = str(caught.value)
    assert "nature entrant 'blocker:Blocker' cannot play on an exact meta-game" in message
    assert "spawn_probabilities" in message and "\n" not in message


def test_the_command_line_takes_a_per_step_nature_beside_learners(blocker, tmp_path, capsys):
    out = tmp_path / "run"
    command = ["tournament", "--out", str(out), "--road", "R1", "--drivers", "hedge,expert"]
    command += ["--natures", "hedge,blocker:Blocker(p=0.5)", "--games", "8", "--steps", "20"]
    assert main([*command, "--iterations", "20", "--seeds", "1", "--no-progress"]) == 0
    summary = pd.read_parquet(out / "summary.parquet")
    assert set(summary["nature"]) == {"hedge", "blocker:Blocker(p=0.5)"}
    capsys.readouterr()


# -- payoff files: the labels name the strategies back ------------------------------------------


def test_a_metagame_file_round_trips_into_a_tournament_by_its_labels(blocker, tmp_path, capsys):
    game_file = tmp_path / "game.csv"
    natures = "mixture,none,blocker:Blocker(p=0.5),two_cars(p=1.0, terrain='fixed')"
    command = ["metagame", "R1", "--drivers", "random,expert", "--natures", natures]
    assert main([*command, "--games", "8", "--steps", "20", "--out", str(game_file)]) == 0
    header = game_file.read_text().splitlines()[0]
    assert "blocker:Blocker(p=0.5)" in header
    scenario = GameSource("payoffs", str(game_file))
    entrants = ("hedge", "blocker:Blocker(p=0.5)", "two_cars(p=1.0, terrain='fixed')", "none")
    tournament = Tournament(
        drivers=("hedge", "expert"), natures=entrants, scenarios=(scenario,), iterations=5, seeds=1
    )
    (ready,) = tournament.prepare()
    for label in entrants[1:]:
        made = parse_entrant(label).make(ready.game.col_names, "nature")
        made.reset(4)
        np.testing.assert_array_equal(made.strategy(), np.eye(4)[ready.game.col_names.index(label)])
    capsys.readouterr()


def test_a_label_is_never_imported_as_a_learner(tmp_path):
    game_file = tmp_path / "game.csv"
    game_file.write_text("driver,nowhere:Blocker,none\nexpert,-0.2,0\nrandom,-0.7,-0.6\n")
    made = parse_entrant("nowhere:Blocker").make(("nowhere:Blocker", "none"), "nature")
    made.reset(2)
    np.testing.assert_array_equal(made.strategy(), [1.0, 0.0])
    out = tmp_path / "run"
    command = ["tournament", "--out", str(out), "--payoffs", str(game_file)]
    command += ["--drivers", "hedge,expert", "--natures", "hedge,nowhere:Blocker"]
    assert main([*command, "--iterations", "5", "--seeds", "1", "--no-progress"]) == 0


def test_a_position_name_for_a_labelled_file_is_refused_with_its_labels(tmp_path, capsys):
    labelled = tmp_path / "game.csv"
    labelled.write_text("driver,mixture,none\nexpert,-0.2,0\nrandom,-0.7,-0.6\n")
    with pytest.raises(TournamentError) as caught:
        parse_entrant("col_1").make(("mixture", "none"), "nature")
    assert str(caught.value) == (
        "nature entrant 'col_1': col_K names the columns of a game without labels; this game "
        "labels its columns mixture, none: name one by its label"
    )
    with pytest.raises(TournamentError, match="this game labels its rows expert, random"):
        parse_entrant("row_0").make(("expert", "random"), "driver")
    command = ["tournament", "--out", str(tmp_path / "run"), "--payoffs", str(labelled)]
    assert main([*command, "--natures", "hedge,col_1", "--iterations", "5"]) == 2
    err = capsys.readouterr().err
    assert "labels its columns mixture, none" in err and err.count("\n") == 1
    # a file without labels is named by position, as before
    bare = parse_entrant("col_1").make(("col_0", "col_1"), "nature")
    bare.reset(2)
    np.testing.assert_array_equal(bare.strategy(), [0.0, 1.0])


def test_a_per_step_nature_that_a_file_does_not_label_is_refused(blocker, tmp_path):
    with pytest.raises(TournamentError, match="is a per-step nature, which plays as a column"):
        parse_entrant("blocker:Blocker").make(("mixture", "none"), "nature")


def test_a_nature_entrant_shadowed_by_a_learner_says_how_to_spell_the_nature():
    """``best_response(budget=0.5)`` among the natures is the learner (rule 1), which takes no
    budget: the refusal says so and names the per-step nature's spelling, which works."""
    with pytest.raises(TournamentError) as caught:
        parse_entrant("best_response(budget=0.5)").make(["left", "right"], "nature")
    message = str(caught.value)
    assert message.startswith("learner 'best_response' takes seed; not budget")
    assert "nature_game.exact.best_response:BestResponseNature" in message
    assert "\n" not in message
    nature = parse_entrant("nature_game.exact.best_response:BestResponseNature(budget=0.5)")
    assert nature.is_nature_policy and not nature.is_learner
    # on the driver side, or where no nature has the name, the learner's own refusal stands
    with pytest.raises(NatureGameError) as plain:
        parse_entrant("best_response(budget=0.5)").make(["up", "down"], "driver")
    assert str(plain.value) == "learner 'best_response' takes seed; not budget"
