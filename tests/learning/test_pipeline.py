"""The whole procedure, quick: its outputs and their schemas, reproducibility, bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from runs_support import TINY

import scenarios
from analysis.reports.reproduce import write_report
from nature_game.base.errors import NatureGameError
from nature_game.base.workers import TaskPool
from nature_game.cli import main
from nature_game.learning import demonstrations as demos
from nature_game.learning.pipeline import QUICK, Settings, reproduce
from nature_game.learning.primitives import LibraryError, load_library

TABLES = {
    "assessment.parquet": [
        "road",
        "policy",
        "seed",
        "steps",
        "deviations_per_step",
        "collisions_per_step",
    ],
    "composition.parquet": ["road", "region", "iteration", "primitive", "weight", "game_value"],
    "primitives.parquet": ["primitive", "driver", "lane", "lane_use", "collisions_per_step"],
    "mwal.parquet": [
        "primitive",
        "iteration",
        "feature",
        "weight",
        "mu",
        "mu_expert",
        "game",
        "value",
    ],
    "demonstrations.parquet": [
        "road",
        "game",
        "t",
        "row",
        "lane",
        "action",
        "reward",
        "deviation",
        "collision",
        "distance_0",
        "distance_1",
        "distance_2",
        "distance_3",
        "distance_4",
    ],
}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "quick"
    assert main(["reproduce", "--out", str(out), "--quick", "--seed", "3", "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The whole pipeline at runs_support's TINY size (seed 3): for the properties that do
    not depend on the run's size (the same tables on one or two jobs, reused primitives,
    another seed), a few seconds where the quick run takes a minute."""
    return reproduce(tmp_path_factory.mktemp("runs") / "tiny", TINY.replace(seed=3))


def read(run, name):
    return pd.read_parquet(run / name)


def test_the_quick_run_writes_every_table_with_its_schema(quick_run):
    for name, columns in TABLES.items():
        assert list(read(quick_run, name).columns) == columns, name
    assert (quick_run / "report.html").is_file() and (quick_run / "report.md").is_file()
    run = json.loads((quick_run / "run.json").read_text())
    assert run["seed"] == 3 and run["quick"] is True
    assert set(run["stages"]) >= {"demonstrate", "train", "compose", "assess"}
    assert not list(quick_run.parent.glob(".*partial*"))  # nothing left over
    # the report names the results directory, not the temporary one it was written in
    markdown = (quick_run / "report.md").read_text(encoding="utf-8")
    assert "the results in `quick`." in markdown and "partial" not in markdown


def test_the_tables_hold_what_the_docs_say(quick_run):
    assessment = read(quick_run, "assessment.parquet")
    # the composite of the run's mode (switch) and, beside it, the paper's mixture
    policies = [f"R{k}" for k in range(1, 9)] + ["composite", "composite (mixture)"]
    assert sorted(assessment["road"].unique()) == list(scenarios.ASSESSMENT)
    assert sorted(assessment["policy"].unique()) == sorted(policies)
    assert len(assessment) == 11 * 10 * QUICK.assess_seeds
    assert (assessment["steps"] == QUICK.assess_steps).all()
    assert assessment[["deviations_per_step", "collisions_per_step"]].stack().between(0, 1).all()

    composition = read(quick_run, "composition.parquet")
    assert sorted(composition["road"].unique()) == sorted(["fig4", "fig5", *scenarios.ASSESSMENT])
    per_step = composition.groupby(["road", "region", "iteration"])
    np.testing.assert_allclose(per_step["weight"].sum(), 1)
    assert (per_step["game_value"].nunique() == 1).all()
    regions = composition.groupby("road")["region"].max() + 1
    assert regions["fig4"] == 3 and regions["fig5"] == 4 and regions["k"] == 9
    first = composition[composition["iteration"] == 1]
    np.testing.assert_allclose(first["weight"], 1 / 8)  # w(1) uniform

    primitives = read(quick_run, "primitives.parquet")
    assert set(primitives["driver"]) == {"expert", "apprentice"}
    np.testing.assert_allclose(primitives.groupby(["primitive", "driver"])["lane_use"].sum(), 1)


def test_same_seed_same_tables_and_figures_with_one_or_two_jobs(tiny_run, tmp_path):
    """Two workers change nothing: the tables, nor the report's figures drawn on the workers.

    Guards a stage whose draws depend on which worker ran a task, and a figure whose bytes
    depend on the process that drew it (the report draws them on the stages' pool).
    """
    again = tmp_path / "jobs2"
    pools = []

    def finish(directory, name, pool):
        pools.append(pool)
        write_report(directory, name=name, pool=pool)

    reproduce(again, TINY.replace(seed=3), jobs=2, finish=finish)
    for name in TABLES:
        pd.testing.assert_frame_equal(read(tiny_run, name), read(again, name), check_exact=True)
    assert len(pools) == 1 and isinstance(pools[0], TaskPool)
    serial = tmp_path / "serial"
    shutil.copytree(tiny_run, serial)
    write_report(serial)  # drawn here, in turn
    drawn = sorted(path.name for path in (serial / "figures").glob("*.png"))
    assert len(drawn) >= 5
    assert drawn == sorted(path.name for path in (again / "figures").glob("*.png"))
    for name in drawn:
        assert (serial / "figures" / name).read_bytes() == (again / "figures" / name).read_bytes()


def test_reusing_the_primitives_gives_the_same_later_stages(tiny_run, tmp_path):
    reused = tmp_path / "reused"
    reproduce(reused, TINY.replace(seed=3), primitives=tiny_run / "primitives")
    for name in ("composition.parquet", "assessment.parquet", "primitives.parquet"):
        pd.testing.assert_frame_equal(read(tiny_run, name), read(reused, name))


def test_another_seed_gives_other_results(tiny_run, tmp_path):
    other = tmp_path / "other"
    reproduce(other, TINY.replace(seed=4), primitives=tiny_run / "primitives")
    a, b = read(tiny_run, "assessment.parquet"), read(other, "assessment.parquet")
    assert not a["deviations_per_step"].equals(b["deviations_per_step"])


def test_an_out_directory_holding_a_run_is_refused_unless_forced(tiny_run, tmp_path, capsys):
    out = tmp_path / "taken"
    shutil.copytree(tiny_run, out)
    before = sorted(p.name for p in out.iterdir())
    assert (
        main(
            [
                "reproduce",
                "--out",
                str(out),
                "--quick",
                "--no-progress",
                "--primitives",
                str(tiny_run / "primitives"),
            ]
        )
        == 2
    )
    assert "already holds a run" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == before
    reproduce(out, TINY.replace(seed=9), primitives=tiny_run / "primitives", force=True)
    assert json.loads((out / "run.json").read_text())["seed"] == 9


def test_a_foreign_directory_is_refused_even_with_force(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    assert main(["reproduce", "--out", str(out), "--quick", "--force", "--no-progress"]) == 2
    assert "holds no nature-game run" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "precious"


def test_a_failing_run_writes_nothing(tmp_path, monkeypatch):
    import nature_game.learning.pipeline as pipeline

    def broken(*args, **kwargs):
        raise RuntimeError("the compose stage broke")

    monkeypatch.setattr(pipeline, "compose_roads", broken)
    out = tmp_path / "never"
    with pytest.raises(RuntimeError, match="broke"):
        reproduce(out, QUICK)
    assert not out.exists()
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        (lambda d: shutil.rmtree(d), "no such primitives directory"),
        (lambda d: (d / "R4.npz").unlink(), "R4's file R4.npz is missing"),
        (lambda d: (d / "library.json").unlink(), "only part of one"),
        (lambda d: (d / "R2.npz").write_bytes(b"junk"), "does not match the manifest's checksum"),
        (
            lambda d: (d / "library.json").write_text(
                (d / "library.json").read_text().replace('"version": 1', '"version": 7')
            ),
            "library format version 7",
        ),
    ],
)
def test_bad_primitive_directories_are_refused(quick_run, tmp_path, damage, words):
    library = tmp_path / "library"
    shutil.copytree(quick_run / "primitives", library)
    damage(library)
    with pytest.raises(LibraryError, match=words):
        load_library(library)


def test_a_road_that_does_not_fit_the_primitives(quick_run, tmp_path, capsys):
    wide = tmp_path / "wide.road"
    wide.write_text("######\n" * 5)
    assert (
        main(
            [
                "compose",
                str(wide),
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--no-progress",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "made for 5 lanes" in err and "6 lanes" in err
    short = tmp_path / "short.road"
    short.write_text("#####\n" * 3)
    assert (
        main(
            [
                "compose",
                str(short),
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "not a multiple of region_length 5" in capsys.readouterr().err


def test_compose_and_assess_commands(quick_run, tmp_path, capsys):
    out = tmp_path / "composed"
    assert (
        main(
            [
                "compose",
                "fig5",
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--iterations",
                "50",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "final weights on fig5" in printed and "game value" in printed
    composition = pd.read_parquet(out / "composition.parquet")
    assert composition["iteration"].max() == 50 and composition["region"].nunique() == 4
    assessed = tmp_path / "assessed"
    assert (
        main(
            [
                "assess",
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--roads",
                "a,b",
                "--steps",
                "200",
                "--seeds",
                "2",
                "--out",
                str(assessed),
                "--no-progress",
            ]
        )
        == 0
    )
    assessment = pd.read_parquet(assessed / "assessment.parquet")
    assert sorted(assessment["road"].unique()) == ["a", "b"] and (assessment["steps"] == 200).all()


def test_terrain_enters_the_game_against_nature(quick_run, tmp_path):
    # a nature learner over every car strategy named with every terrain strategy named
    out = tmp_path / "terrain"
    command = ["compose", "fig4", "--primitives", str(quick_run / "primitives"), "--quick"]
    options = ["--iterations", "40", "--no-progress", "--nature-learner", "mw"]
    terrain = ["--nature-cars", "random_lane,two_cars", "--nature-terrain", "fixed,narrowing"]
    assert main([*command, *options, *terrain, "--out", str(out)]) == 0
    nature = pd.read_parquet(out / "composition_nature.parquet")
    assert list(dict.fromkeys(nature["strategy"])) == [
        "random_lane+fixed",
        "random_lane+narrowing",
        "two_cars+fixed",
        "two_cars+narrowing",
    ]
    # nature learns that narrowing the road costs the driver: its weight moves there
    last = nature[nature["iteration"] == nature["iteration"].max()]
    narrowing = last[last["strategy"].str.endswith("+narrowing")].groupby("region")["weight"]
    assert (narrowing.sum() > 0.5).all()
    assert main([*command, "--nature-terrain", "fixed,flood"]) == 2


def test_a_users_nature_enters_the_game_against_nature(quick_run, tmp_path, monkeypatch):
    # a per-step nature of the user's own, with keyword arguments, composes a road; not
    # known to be Markov, each game drives the road before a region itself
    (tmp_path / "stubborn.py").write_text(
        "import numpy as np\n"
        "from nature_game import NATURE, Policy\n"
        "class Stubborn(Policy):\n"
        "    agent = NATURE\n"
        "    def __init__(self, *, lane=0, seed=None):\n"
        "        super().__init__(seed=seed)\n"
        "        self.lane = lane\n"
        "    def act_batch(self, observation, info):\n"
        "        mask = observation['action_mask']\n"
        "        one = self.rules.action_of({self.lane})\n"
        "        return np.where(mask[:, one] > 0, one, 0)\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    out = {}
    for lane in (0, 2):
        out[lane] = tmp_path / f"lane{lane}"
        command = ["compose", "fig4", "--primitives", str(quick_run / "primitives"), "--quick"]
        nature = ["--nature", f"stubborn:Stubborn(lane={lane})", "--iterations", "20"]
        assert main([*command, *nature, "--out", str(out[lane]), "--no-progress"]) == 0
    weights = {lane: pd.read_parquet(path / "composites.parquet") for lane, path in out.items()}
    assert not np.allclose(weights[0]["weight"], weights[2]["weight"])  # the lane mattered
    command = ["compose", "fig4", "--primitives", str(quick_run / "primitives"), "--quick"]
    assert main([*command, "--nature", "stubborn:Stubborn(side=1)"]) == 2


def test_the_settings_of_a_game_with_terrain():
    paper = Settings()
    assert not paper.game_rules("fig4").terrain_control
    assert list(paper.strategies()) == ["random_lane", "random_paved_lane", "two_cars"]
    terrain = Settings(terrain="fixed,pothole")
    assert terrain.game_rules("fig4").terrain_control
    nature = terrain.game_nature()
    assert nature.cars.name == "mixture" and [t.name for t in nature.terrain.components] == [
        "fixed",
        "pothole",
    ]
    assert len(terrain.strategies()) == 6
    with pytest.raises(NatureGameError, match="unknown terrain strategy 'flood'"):
        Settings(terrain="flood")


def test_compose_with_other_learners(quick_run, tmp_path, capsys):
    out = tmp_path / "learners"
    assert (
        main(
            [
                "compose",
                "fig4",
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--iterations",
                "60",
                "--driver-learner",
                "regret_matching",
                "--nature-learner",
                "hedge",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "nature's strategy at the last iteration" in printed
    nature = pd.read_parquet(out / "composition_nature.parquet")
    assert set(nature["strategy"]) == {"random_lane", "random_paved_lane", "two_cars"}
    np.testing.assert_allclose(nature.groupby(["region", "iteration"])["weight"].sum(), 1)
    assert (
        main(
            [
                "compose",
                "fig4",
                "--primitives",
                str(quick_run / "primitives"),
                "--quick",
                "--driver-learner",
                "hegde",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "unknown learner 'hegde'" in capsys.readouterr().err


def test_user_demonstrations_and_bad_ones(quick_run, tmp_path, capsys):
    frame = read(quick_run, "demonstrations.parquet")
    mine = tmp_path / "mine.parquet"
    demos.save(frame[frame["road"].isin(["R1", "R3"])], mine)
    library = tmp_path / "lib"
    assert (
        main(
            [
                "train",
                "--out",
                str(library),
                "--roads",
                "R1,R3",
                "--demonstrations",
                str(mine),
                "--quick",
                "--no-progress",
            ]
        )
        == 0
    )
    assert load_library(library).names == ["R1", "R3"]
    bad = tmp_path / "bad.parquet"
    frame.drop(columns=["lane"]).to_parquet(bad)
    assert (
        main(
            [
                "train",
                "--out",
                str(tmp_path / "lib2"),
                "--demonstrations",
                str(bad),
                "--quick",
                "--no-progress",
            ]
        )
        == 2
    )
    assert f"{bad}: missing column(s) lane" in capsys.readouterr().err
    assert not (tmp_path / "lib2").exists()
    # demonstrations for other roads than asked for
    assert (
        main(
            [
                "train",
                "--out",
                str(tmp_path / "lib3"),
                "--roads",
                "R5",
                "--demonstrations",
                str(mine),
                "--quick",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "no demonstrations on road 'R5'" in capsys.readouterr().err
