"""Bad input on the command line: one clear line, exit status 2 (130 for Ctrl-C), nothing written.

The commands run in-process through ``nature_game.cli.main`` (fast); only the
signal tests start a subprocess.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nature_game import cli_types
from nature_game.cli import build_parser, main

#: The least each command needs besides the option under test (files are made in tmp_path).
MINIMAL = {
    "play": ["play", "R1", "--nature", "none"],
    "reproduce": ["reproduce", "--out", "{tmp}/out"],
    "train": ["train", "--out", "{tmp}/out"],
    "compose": ["compose", "R1", "--primitives", "{tmp}/lib"],
    "assess": ["assess", "--primitives", "{tmp}/lib"],
    "metagame": ["metagame", "R1"],
    "equilibrium": ["equilibrium", "--payoffs", "{tmp}/game.csv"],
    "tournament": ["tournament", "--out", "{tmp}/out", "--payoffs", "{tmp}/game.csv"],
    "selfplay": [
        *("selfplay", "--out", "{tmp}/out", "--payoffs", "{tmp}/game.csv"),
        *("--driver", "hedge", "--nature", "hedge"),
    ],
    "roads": ["roads"],
    "report": ["report", "{tmp}/out"],
}


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _taking(option: str) -> list[str]:
    return sorted(
        name
        for name, sub in _commands().items()
        if any(option in action.option_strings for action in sub._actions)
    )


def _argv(command: str, tmp_path: Path, *extra: str) -> list[str]:
    (tmp_path / "game.csv").write_text("1,-1\n-1,1\n")
    return [arg.format(tmp=tmp_path) for arg in MINIMAL[command]] + list(extra)


def _refused(argv: list[str], capsys) -> str:
    """Run ``argv``; assert exit status 2 and one line on standard error; return that line."""
    try:
        status = main(argv)
    except SystemExit as exit_:  # argparse's refusals
        status = exit_.code
    assert status == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    return lines[0]


def _written(tmp_path: Path) -> list[str]:
    return sorted(p.name for p in tmp_path.iterdir() if p.name != "game.csv")


def test_every_command_is_known_to_these_tests():
    assert set(_commands()) == set(MINIMAL)


# -- 1. seeds ------------------------------------------------------------------------------


def test_these_commands_take_a_seed():
    assert _taking("--seed") == sorted(
        ["play", "reproduce", "train", "compose", "assess", "metagame", "tournament", "selfplay"]
    )


@pytest.mark.parametrize("command", _taking("--seed"))
@pytest.mark.parametrize("value", ["-1", "-9223372036854775808", str(2**63), "1.5", "x", ""])
def test_a_seed_out_of_range_is_one_line_in_every_command(command, value, tmp_path, capsys):
    line = _refused(_argv(command, tmp_path, "--seed", value), capsys)
    assert f"nature-game {command}: error: argument --seed: must be a seed" in line
    assert _written(tmp_path) == []


@pytest.mark.parametrize("command", _taking("--seed"))
def test_every_command_reads_its_seed_with_the_one_seed_type(command):
    (seed,) = [a for a in _commands()[command]._actions if "--seed" in a.option_strings]
    assert seed.type is cli_types.seed


def test_the_largest_seed_plays(capsys):
    assert main(["play", "R1", "--nature", "none", "--steps", "2", "--seed", str(2**63 - 1)]) == 0


# -- integers ------------------------------------------------------------------------------


@given(st.integers(0, 10**12), st.integers(0, 6))
def test_an_integer_reads_back_in_every_unambiguous_notation(value, exponent):
    for text in (str(value), f"{value:_}", f"{value}.0", f" {value} ", f"+{value}"):
        assert cli_types.integer(text) == value
    assert cli_types.integer(f"{value}e{exponent}") == value * 10**exponent
    assert cli_types.integer(f"{value * 10**exponent}e-{exponent}") == value


@pytest.mark.parametrize("text", ["1e9", "1E9", "2.5e3", "1_000", "+7"])
def test_scientific_notation_of_a_whole_number_is_an_integer(text):
    assert cli_types.integer(text) == int(float(text.replace("_", "")))


@pytest.mark.parametrize(
    "text", ["1.5", "1e-3", "nan", "inf", "-inf", "1e31", "1e999999999", "0x10"]
)
def test_an_integer_option_refuses_what_is_not_a_whole_number(text):
    with pytest.raises(argparse.ArgumentTypeError, match="must be an integer"):
        cli_types.integer(text)


def test_an_iteration_count_in_scientific_notation_is_read_as_an_integer():
    args = build_parser().parse_args(
        ["compose", "R1", "--primitives", "lib", "--iterations", "1e3"]
    )
    assert args.iterations == 1000 and isinstance(args.iterations, int)


@pytest.mark.parametrize(
    ("command", "option"),
    [
        (command, option)
        for option in ("--steps", "--games", "--iterations", "--seeds", "--jobs", "--columns")
        for command in _taking(option)
    ],
)
@pytest.mark.parametrize("value", ["0", "-3", "2.5", "nan"])
def test_a_size_that_is_not_a_positive_integer_is_one_line(
    command, option, value, tmp_path, capsys
):
    line = _refused(_argv(command, tmp_path, option, value), capsys)
    assert f"argument {option}: must be a positive integer" in line
    assert _written(tmp_path) == []


@pytest.mark.parametrize("value", ["nan", "-0.1", "1.5", "inf", "half"])
def test_a_spawn_probability_outside_0_1_is_one_line(value, capsys):
    line = _refused(["play", "R1", "--nature", "mixture", "--p", value], capsys)
    assert "argument --p: must be" in line and "[0, 1]" in line


def test_a_missing_argument_is_one_line_not_the_usage(capsys):
    line = _refused(["play", "R1"], capsys)
    assert line.startswith("nature-game play: error: the following arguments are required")
    assert "see nature-game play --help" in line


# -- 4. --png ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("png", "words"),
    [
        (".", "is a directory"),
        ("frames.jpg", "name it *.png"),
        ("frames", "name it *.png"),
        ("missing/frames.png", "does not exist"),
    ],
)
def test_play_checks_its_png_before_playing(png, words, tmp_path, capsys):
    line = _refused(
        ["play", "R1", "--nature", "none", "--steps", "3", "--png", str(tmp_path / png)], capsys
    )
    assert "argument --png" in line and words in line
    assert not any(tmp_path.iterdir())
