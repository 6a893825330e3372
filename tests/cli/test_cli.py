"""The command line: ``nature-game roads`` and ``nature-game play``."""

from __future__ import annotations

import shutil
import subprocess

import matplotlib.image
import pytest

import scenarios
from nature_game import rollout
from nature_game.cli import main


def test_roads_lists_and_draws_every_builtin_road(capsys):
    assert main(["roads"]) == 0
    out = capsys.readouterr().out
    for name in scenarios.names():
        assert f"\n{name}: " in "\n" + out
    assert "fig4: 15 rows x 5 lanes, 3 regions (NARROW, CORNERS, NARROW)" in out
    assert "R3: 5 rows x 5 lanes, 1 region\n    4 .#.#.\n" in out


def test_roads_draws_a_user_file(tmp_path, capsys):
    path = tmp_path / "mine.road"
    path.write_text(".#.#.\n" * 5)
    assert main(["roads", str(path)]) == 0
    assert ".#.#.   <- region 0" in capsys.readouterr().out


def test_play_shows_every_frame_and_matches_rollout(tmp_path, capsys):
    png = tmp_path / "frames.png"
    assert (
        main(
            [
                "play",
                "fig4",
                "--nature",
                "mixture",
                "--steps",
                "12",
                "--seed",
                "4",
                "--png",
                str(png),
                "--columns",
                "4",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert out.count("driver in lane") == 13  # the start and 12 steps
    assert "step 12: reward" in out
    frame = rollout("random", "mixture", "fig4", games=1, steps=12, seed=4)
    deviations, collisions = int(frame.loc[0, "deviations"]), int(frame.loc[0, "collisions"])
    assert f"12 steps: {deviations} off the road, {collisions} collisions" in out
    image = matplotlib.image.imread(png)
    # 13 frames of 6x5 cells of 24 px, 4 per line, 6 px gaps: 4 lines
    assert image.shape[:2] == (4 * (144 + 6) + 6, 4 * (120 + 6) + 6)


def test_play_with_terrain(capsys):
    assert main(["play", "R2", "--nature", "none", "--terrain", "narrowing", "--steps", "6"]) == 0
    assert "off the road" in capsys.readouterr().out  # R2 narrowed loses lane 0


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["play", "nowhere", "--nature", "mixture"], "unknown road (or road file) 'nowhere'"),
        (["play", "R1", "--nature", "hail"], "unknown nature strategy 'hail'"),
        (["play", "R1", "--nature", "mixture", "--terrain", "flood"], "unknown terrain strategy"),
        (["roads", "R9"], "unknown road (or road file) 'R9'"),
    ],
)
def test_bad_input_is_one_line_and_status_2(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("nature-game: error: ") and words in err and "Traceback" not in err


def test_a_malformed_road_file_names_its_line_and_column(tmp_path, capsys):
    path = tmp_path / "bad.road"
    path.write_text("#####\n" * 4 + "##o##\n")
    assert main(["play", str(path), "--nature", "none"]) == 2
    assert f"{path}, line 5, column 3: unexpected character 'o'" in capsys.readouterr().err


def test_argument_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as caught:
        main(["play", "R1", "--nature", "mixture", "--steps", "0"])
    assert caught.value.code == 2
    assert "must be a positive integer" in capsys.readouterr().err


@pytest.mark.skipif(
    shutil.which("nature-game") is None, reason="the console script is not installed"
)
def test_the_console_script():
    done = subprocess.run(
        ["nature-game", "roads", "R1"], capture_output=True, text=True, check=True
    )
    assert done.stdout.startswith("R1: 5 rows x 5 lanes")
