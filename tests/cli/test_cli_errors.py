"""Bad input on the command line: one clear line, exit status 2 (130 for Ctrl-C), nothing written.

The commands run in-process through ``nature_game.cli.commands`` (fast); only the
signal tests start a subprocess.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import start_as_a_terminal_would

from nature_game.base.errors import ParameterError
from nature_game.cli import build_parser, main

#: The least each command needs besides the option under test (files are made in tmp_path).
MINIMAL = {
    "play": ["play", "R1", "--nature", "none"],
    "reproduce": ["reproduce", "--out", "{tmp}/out", "--quick", "--no-progress"],
    "train": ["train", "--out", "{tmp}/out", "--quick", "--no-progress"],
    "compose": ["compose", "R1", "--primitives", "{tmp}/lib"],
    "assess": ["assess", "--primitives", "{tmp}/lib"],
    "metagame": ["metagame", "R1"],
    "exploit": ["exploit", "R1", "--driver", "random"],
    "equilibrium": ["equilibrium", "--payoffs", "{tmp}/game.csv"],
    "tournament": ["tournament", "--out", "{tmp}/out", "--payoffs", "{tmp}/game.csv"],
    "selfplay": [
        *("selfplay", "--out", "{tmp}/out", "--payoffs", "{tmp}/game.csv"),
        *("--driver", "hedge", "--nature", "hedge"),
    ],
    "roads": ["roads"],
    "report": ["report", "{tmp}/out"],
    "claims": ["claims", "--out", "{tmp}/out", "--seeds", "1", "--quick", "--no-progress"],
    "minimax": ["minimax", "R1"],
    "grow": ["grow", "R1", "--primitives", "{tmp}/lib", "--out", "{tmp}/out"],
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
        [
            *("play", "reproduce", "train", "compose", "assess", "metagame", "tournament"),
            *("selfplay", "claims"),
        ]
    )


@pytest.mark.parametrize("command", _taking("--seed"))
@pytest.mark.parametrize("value", ["-1", "-9223372036854775808", str(2**63), "1.5", "x", ""])
def test_a_seed_out_of_range_is_one_line_in_every_command(command, value, tmp_path, capsys):
    line = _refused(_argv(command, tmp_path, "--seed", value), capsys)
    assert f"nature-game {command}: error: argument --seed: must be a seed" in line
    assert _written(tmp_path) == []


@pytest.mark.parametrize("command", _taking("--seed"))
def test_every_command_reads_its_seed_with_the_one_seed_type(command):
    from nature_game.cli import types as cli_types

    (seed,) = [a for a in _commands()[command]._actions if "--seed" in a.option_strings]
    assert seed.type is cli_types.seed


def test_the_largest_seed_plays(capsys):
    assert main(["play", "R1", "--nature", "none", "--steps", "2", "--seed", str(2**63 - 1)]) == 0


# -- integers ------------------------------------------------------------------------------


@given(st.integers(0, 10**12), st.integers(0, 6))
def test_an_integer_reads_back_in_every_unambiguous_notation(value, exponent):
    from nature_game.cli import types as cli_types

    for text in (str(value), f"{value:_}", f"{value}.0", f" {value} ", f"+{value}"):
        assert cli_types.integer(text) == value
    assert cli_types.integer(f"{value}e{exponent}") == value * 10**exponent
    assert cli_types.integer(f"{value * 10**exponent}e-{exponent}") == value


@pytest.mark.parametrize("text", ["1e9", "1E9", "2.5e3", "1_000", "+7"])
def test_scientific_notation_of_a_whole_number_is_an_integer(text):
    from nature_game.cli import types as cli_types

    assert cli_types.integer(text) == int(float(text.replace("_", "")))


@pytest.mark.parametrize(
    "text", ["1.5", "1e-3", "nan", "inf", "-inf", "1e31", "1e999999999", "0x10"]
)
def test_an_integer_option_refuses_what_is_not_a_whole_number(text):
    from nature_game.cli import types as cli_types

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


# -- 2. Ctrl-C -----------------------------------------------------------------------------


def _interrupting(monkeypatch, error: BaseException):
    """Make every command's ``run`` raise ``error`` (as Ctrl-C would, wherever it lands)."""
    import nature_game.cli.commands as cli

    real = cli.build_parser

    def build():
        parser = real()
        for sub in _subcommands(parser).values():
            sub.set_defaults(run=lambda args: (_ for _ in ()).throw(error))
        return parser

    monkeypatch.setattr(cli, "build_parser", build)


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _status(argv: list[str]) -> int:
    try:
        return main(argv)
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C escaped main as a KeyboardInterrupt traceback")
    except SystemError:
        pytest.fail("Ctrl-C in a compiled kernel escaped main as a SystemError traceback")


def _numba_interrupt() -> SystemError:
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as err:
            raise SystemError(
                "<built-in function step> returned a result with an exception set"
            ) from err
    except SystemError as err:
        return err


@pytest.mark.parametrize("command", sorted(MINIMAL))
@pytest.mark.parametrize("how", ["python", "numba"])
def test_ctrl_c_in_any_command_is_one_line_and_status_130(
    command, how, tmp_path, monkeypatch, capsys
):
    _interrupting(monkeypatch, KeyboardInterrupt() if how == "python" else _numba_interrupt())
    assert _status(_argv(command, tmp_path)) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"nature-game: interrupted: {command} stopped"]


def test_a_system_error_that_is_not_ctrl_c_is_not_called_an_interrupt(tmp_path, monkeypatch):
    _interrupting(monkeypatch, SystemError("a real one"))
    with pytest.raises(SystemError, match="a real one"):
        main(_argv("play", tmp_path))


def _group(pgid: int) -> list[str]:
    """The live processes of process group ``pgid`` (their command lines)."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(cmdline.replace(b"\0", b" ").decode(errors="replace"))
    return alive


def _workers(pid: int) -> int:
    """How many pool workers (``spawn_main``) process ``pid`` has started."""
    return sum("spawn_main" in line for line in _group(pid))


def _interrupt_when_working(argv: list[str], cwd: Path, ready) -> subprocess.CompletedProcess:
    """Start ``nature-game argv`` in its own group, Ctrl-C the group once ``ready(pid)``."""
    process = start_as_a_terminal_would(
        [sys.executable, "-m", "nature_game.cli", *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a group of its own, as a terminal's job
    )
    deadline = time.monotonic() + 120
    while not ready(process.pid):
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(
                f"the command ended before it could be interrupted: {process.stderr.read()}"
            )
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    stdout, stderr = process.communicate(timeout=120)
    deadline = time.monotonic() + 10
    while _group(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _group(process.pid)
    if left:
        os.killpg(process.pid, signal.SIGKILL)
    assert not left, f"processes left running after Ctrl-C: {left}"
    return subprocess.CompletedProcess(argv, process.returncode, stdout, stderr)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the processes from /proc")
def test_ctrl_c_during_reproduce_with_two_workers_stops_them_all_in_one_line(tmp_path):
    done = _interrupt_when_working(
        ["reproduce", "--quick", "--out", "run", "--jobs", "2", "--no-progress"],
        tmp_path,
        lambda pid: _workers(pid) >= 2,
    )
    assert done.returncode == 130, done.stderr
    assert done.stderr.strip().splitlines() == ["nature-game: interrupted: reproduce stopped"]
    assert not any(tmp_path.iterdir())  # neither the run nor its temporary folder


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the processes from /proc")
def test_ctrl_c_during_a_tournament_on_two_workers_prints_no_worker_traceback(tmp_path):
    (tmp_path / "game.csv").write_text("1,-1,0\n-1,1,0\n0,0,1\n")
    out = tmp_path / "out"
    done = _interrupt_when_working(
        [
            *("tournament", "--out", "out", "--payoffs", "game.csv", "--iterations", "2000"),
            *("--seeds", "8", "--batch", "8", "--jobs", "2", "--no-progress", "--no-report"),
        ],
        tmp_path,
        lambda pid: _workers(pid) >= 2 and any((out / "parts").glob("*.summary.parquet")),
    )
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr
    assert "--resume" in done.stderr


# -- 3. --scheduler ------------------------------------------------------------------------


def _tournament_on(address: str, tmp_path: Path, *extra: str) -> list[str]:
    small = ("--iterations", "5", "--seeds", "1", "--no-progress")
    return [*_argv("tournament", tmp_path, *small), "--scheduler", address, *extra]


@pytest.mark.parametrize(
    "address",
    [
        "not a url",
        "",
        "tcp://host",
        "http://host:8786",
        "tcp://host:99999",
        " tcp://host:1",
        "tcp://:1",
    ],
)
def test_a_malformed_scheduler_address_is_one_line_before_anything(address, tmp_path, capsys):
    started = time.monotonic()
    line = _refused(_tournament_on(address, tmp_path), capsys)
    assert f"{address!r} is not the address of a Dask scheduler" in line
    assert "tcp://127.0.0.1:8786" in line  # the form it should have
    assert time.monotonic() - started < 5  # no connection was tried
    assert _written(tmp_path) == []


@pytest.fixture
def silent_server():
    """A port that accepts connections and never says a word."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(8)  # the kernel completes the connections; nobody reads them
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.fixture
def chatty_server():
    """A port that answers every connection with something that is no Dask message."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.2)
    stop = threading.Event()

    def answer() -> None:
        while not stop.is_set():
            try:
                connection, _ = server.accept()
            except OSError:
                continue
            with connection:
                connection.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n" * 4)

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join()
    server.close()


def test_a_scheduler_that_never_answers_is_one_line_after_the_stated_timeout(
    silent_server, tmp_path, capsys
):
    started = time.monotonic()
    line = _refused(_tournament_on(silent_server, tmp_path, "--scheduler-timeout", "1"), capsys)
    assert f"could not reach the Dask scheduler at {silent_server}: no answer within 1 s" in line
    assert time.monotonic() - started < 1 + 10
    assert _written(tmp_path) == []


def test_a_server_that_is_no_scheduler_is_one_line(chatty_server, tmp_path, capsys):
    line = _refused(_tournament_on(chatty_server, tmp_path, "--scheduler-timeout", "2"), capsys)
    assert f"could not reach the Dask scheduler at {chatty_server}" in line
    assert _written(tmp_path) == []


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_the_scheduler_timeout_is_a_positive_number_of_seconds(value, tmp_path, capsys):
    line = _refused(_argv("tournament", tmp_path, "--scheduler-timeout", value), capsys)
    assert "argument --scheduler-timeout: must be a positive number of seconds" in line


# -- 6. narrow roads -----------------------------------------------------------------------


def _road(tmp_path: Path, lanes: int) -> str:
    path = tmp_path / f"w{lanes}.road"
    path.write_text(("#" * lanes + "\n") * 5)
    return str(path)


@given(st.integers(1, 16))
def test_the_default_max_spawn_is_two_or_every_lane_of_a_narrower_road(lanes):
    from nature_game import Road
    from nature_game.game.rules import Rules

    road = Road(np.ones((5, lanes)), 5)
    assert Rules(road).max_spawn == min(2, lanes)
    assert Rules(road, max_spawn=lanes).max_spawn == lanes  # what is given is kept
    with pytest.raises(ParameterError, match=f"max_spawn must be in 0..{lanes}"):
        Rules(road, max_spawn=lanes + 1)


@pytest.mark.parametrize("lanes", [1, 2])
@pytest.mark.parametrize(
    "nature", ["random_lane", "random_paved_lane", "two_cars", "mixture", "none"]
)
def test_play_drives_a_road_of_one_or_two_lanes_against_every_nature(
    lanes, nature, tmp_path, capsys
):
    road = _road(tmp_path, lanes)
    assert main(["play", road, "--nature", nature, "--steps", "12", "--seed", "3"]) == 0
    assert "12 steps:" in capsys.readouterr().out


def test_two_cars_spawns_one_car_on_a_road_of_one_lane():
    from nature_game.game.rules import Rules
    from nature_game.policies.episodes import Episodes
    from nature_game.policies.nature import nature_policy
    from nature_game.policies.policy import RandomDriver

    rules = Rules(_one_lane())
    episodes = Episodes(rules, nature_policy("two_cars"), RandomDriver(), games=256, seed=1)
    spawned = np.concatenate([step.spawned.sum(axis=1) for _, _, step in episodes.play(20)])
    assert set(np.unique(spawned)) == {0, 1}  # never two cars in one lane


def _one_lane():
    from nature_game import Road

    return Road(np.ones((5, 1)), 5)


@pytest.mark.parametrize("lanes", [1, 2])
def test_the_meta_game_commands_play_a_road_of_one_or_two_lanes(lanes, tmp_path, capsys):
    road = _road(tmp_path, lanes)
    small = ["--iterations", "20", "--seeds", "1", "--no-progress", "--no-report"]
    small += ["--drivers", "hedge,expert", "--natures", "regret_matching,two_cars"]
    assert main(["metagame", road, "--games", "8", "--steps", "10"]) == 0
    assert (
        main(["tournament", "--out", str(tmp_path / "t"), "--road", road, *small, "--games", "8"])
        == 0
    )
    assert (
        main(["tournament", "--out", str(tmp_path / "x"), "--road", road, "--exact", *small]) == 0
    )
    env = [*small, "--in-env", "--steps", "10"]
    assert main(["tournament", "--out", str(tmp_path / "e"), "--road", road, *env]) == 0
    assert main(["roads", road]) == 0
    assert f"5 rows x {lanes} lanes" in capsys.readouterr().out


def test_a_library_learned_on_a_road_file_of_one_lane_composes_and_assesses_it(tmp_path, capsys):
    road = _road(tmp_path, 1)
    library = tmp_path / "lib"
    quick = ["--quick", "--no-progress"]
    assert main(["train", "--out", str(library), "--roads", road, *quick]) == 0
    # the primitive is saved inside the library, not beside the road file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib", "w1.road"]
    assert main(["compose", road, "--primitives", str(library), *quick, "--iterations", "20"]) == 0
    assert (
        main(["assess", "--primitives", str(library), "--roads", road, *quick, "--steps", "50"])
        == 0
    )
    assert "deviations per step" in capsys.readouterr().out


def test_a_library_of_five_lanes_on_a_road_of_one_says_what_to_do(tmp_path, capsys):
    road = _road(tmp_path, 1)
    library = tmp_path / "lib"
    assert main(["train", "--out", str(library), "--roads", "R1", "--quick", "--no-progress"]) == 0
    capsys.readouterr()
    line = _refused(["compose", road, "--primitives", str(library), "--quick"], capsys)
    assert "5 lanes" in line and "this game has 1 lane" in line


# -- 7. a payoff file that cannot be read --------------------------------------------------

_READERS = ["equilibrium", "tournament", "selfplay"]


def _with_payoffs(command: str, tmp_path: Path, payoffs: Path) -> list[str]:
    argv = _argv(command, tmp_path)
    argv[argv.index(str(tmp_path / "game.csv"))] = str(payoffs)
    return argv


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda path: None, "no such payoff file"),
        (lambda path: path.mkdir(), "a directory, not a payoff file"),
        (
            lambda path: os.mkfifo(path),
            "not a regular file (a device or a pipe), not a payoff file",
        ),
    ],
    ids=["missing", "directory", "pipe"],
)
def test_a_payoff_file_that_cannot_be_read_has_one_wording_in_every_command(
    make, words, tmp_path, capsys
):
    payoffs = tmp_path / "g.csv"
    make(payoffs)
    lines = {
        command: _refused(_with_payoffs(command, tmp_path, payoffs), capsys) for command in _READERS
    }
    assert set(lines.values()) == {f"nature-game: error: {payoffs}: {words}"}, lines
    assert _written(tmp_path) == (["g.csv"] if payoffs.exists() else [])


def test_an_unreadable_payoff_file_has_one_wording_in_every_command(tmp_path, monkeypatch, capsys):
    payoffs = tmp_path / "g.csv"
    payoffs.write_text("1,-1\n-1,1\n")
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: real(p, mode) and Path(p) != payoffs)
    lines = {
        command: _refused(_with_payoffs(command, tmp_path, payoffs), capsys) for command in _READERS
    }
    assert set(lines.values()) == {
        f"nature-game: error: {payoffs}: cannot read the payoff file (permission denied)"
    }


# -- 5. memory -----------------------------------------------------------------------------

GiB = 1 << 30


@pytest.fixture
def machine_of_4_gib(monkeypatch):
    """This machine, with 4 GiB available (so the refusals do not depend on the machine).

    Should a run not be refused, it must not take the machine: no worker process may
    start, and this process may not grow by more than 4 GiB (it gets a MemoryError).
    """
    import concurrent.futures
    import resource

    from nature_game.cli import memory

    monkeypatch.setattr(memory, "available", lambda: 4 * GiB)

    def no_workers(*args, **kwargs):
        raise AssertionError("a worker process was started")

    monkeypatch.setattr(concurrent.futures.ProcessPoolExecutor, "submit", no_workers)
    limit = resource.getrlimit(resource.RLIMIT_AS)
    size = int(Path("/proc/self/statm").read_text().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    resource.setrlimit(resource.RLIMIT_AS, (size + 4 * GiB, limit[1]))
    yield
    resource.setrlimit(resource.RLIMIT_AS, limit)


@pytest.mark.parametrize(
    ("command", "extra", "words"),
    [
        ("metagame", ["--games", "1e8"], "metagame with 2 drivers x 5 natures x 100000000 games"),
        ("play", ["--steps", "1e6", "--png", "{tmp}/f.png"], "play --png with 1000000 steps"),
        ("tournament", ["--seeds", "1e8"], "100000000 seeds x 64 pairings"),
        ("tournament", ["--iterations", "1e9", "--log-every", "1"], "logged 1000000000 times"),
        ("selfplay", ["--iterations", "1e9", "--log-every", "1"], "logged 1000000000 times"),
        (
            "tournament",
            ["--jobs", "1000", "--batch", "1", "--iterations", "2", "--seeds", "100"],
            "1000 worker processes (--jobs 1000)",
        ),
    ],
)
def test_a_run_too_big_for_the_memory_is_refused_with_its_estimate_before_it_starts(
    command, extra, words, machine_of_4_gib, tmp_path, capsys
):
    started = time.monotonic()
    argv = _argv(command, tmp_path, *(arg.format(tmp=tmp_path) for arg in extra))
    line = _refused(argv, capsys)
    assert words in line
    assert "of memory, more than the 4 GiB this machine has available" in line
    assert re.search(r"needs about [0-9.]+ [GT]iB of memory", line)
    assert time.monotonic() - started < 10
    assert _written(tmp_path) == []


def test_a_road_meta_game_too_big_for_the_memory_is_refused(machine_of_4_gib, tmp_path, capsys):
    argv = ["tournament", "--out", str(tmp_path / "out"), "--road", "R1", "--games", "1e8"]
    line = _refused(argv, capsys)
    assert "meta-games of 100000000 games a pair" in line and "needs about" in line
    assert _written(tmp_path) == []


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A small primitive library (R1 and R3, the quick settings)."""
    directory = tmp_path_factory.mktemp("library") / "lib"
    assert (
        main(["train", "--out", str(directory), "--roads", "R1,R3", "--quick", "--no-progress"])
        == 0
    )
    return directory


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["compose", "fig4", "--iterations", "1e8"], "compose on fig4 with 100000000 iterations"),
        (["assess", "--roads", "a", "--seeds", "1e9"], "assess with 1000000000 seeds x 3 policies"),
    ],
)
def test_a_composition_or_assessment_too_big_for_the_memory_is_refused(
    argv, words, library, machine_of_4_gib, tmp_path, capsys
):
    out = tmp_path / "out"
    line = _refused(
        [*argv, "--primitives", str(library), "--out", str(out), "--no-progress"], capsys
    )
    assert words in line and "needs about" in line
    assert not out.exists()


def test_the_memory_refusal_states_the_estimate_and_what_is_available():
    from nature_game.cli import memory

    memory.check(3 * GiB, "a run", free=4 * GiB)  # fits
    with pytest.raises(
        memory.MemoryRefusal, match=r"^a run needs about 5 GiB of memory, more than the 4 GiB"
    ):
        memory.check(5 * GiB, "a run", free=4 * GiB)


@pytest.mark.skipif(not hasattr(os, "sysconf"), reason="needs the machine's page counts")
def test_the_available_memory_is_read_from_the_machine():
    from nature_game.cli import memory

    free = memory.available()
    total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    assert free is not None and 1 << 20 < free <= total


def _traced_peak(run) -> int:
    import tracemalloc

    run()  # compiled and warm
    tracemalloc.start()
    try:
        run()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("lanes", [2, 5, 16])
def test_the_engine_estimate_bounds_what_a_meta_game_estimate_allocates(lanes):
    from nature_game import Road
    from nature_game.cli import memory
    from nature_game.game.rules import Rules
    from nature_game.policies.metagame import estimate
    from nature_game.policies.nature import CAR_STRATEGIES, nature_policy
    from nature_game.policies.rollout import driver_policy

    rules = Rules(Road(np.ones((5, lanes)), 5))
    drivers = {name: driver_policy(name, seed=0) for name in ("random", "expert")}
    natures = {name: nature_policy(name) for name in CAR_STRATEGIES}
    games = 2000
    peak = _traced_peak(lambda: estimate(drivers, natures, rules, games=games, steps=3))
    predicted = memory.engine_bytes(rules, len(drivers) * len(natures) * games)
    assert peak <= predicted <= 1.5 * peak


def test_play_without_png_keeps_no_frames(monkeypatch, capsys):
    from nature_game.envs import render

    drawn = []
    real = render.image
    monkeypatch.setattr(render, "image", lambda *a, **k: drawn.append(1) or real(*a, **k))
    assert main(["play", "R1", "--nature", "mixture", "--steps", "30"]) == 0
    assert drawn == []


def test_the_argument_types_examples_run():
    import doctest

    from nature_game.cli import types as cli_types

    result = doctest.testmod(cli_types)
    assert result.attempted > 0 and result.failed == 0


# -- 8. what a careless user finds ---------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["play", "", "--nature", "none"],
        ["roads", ""],
        ["metagame", ""],
        ["tournament", "--out", "{tmp}/o", "--road", " "],
    ],
)
def test_an_empty_road_name_is_an_unknown_road_not_the_working_directory(argv, tmp_path, capsys):
    line = _refused([arg.format(tmp=tmp_path) for arg in argv], capsys)
    assert "unknown road (or road file) ''" in line or "names no road" in line
    assert "is not a road file" not in line


@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("train", "--roads"),
        ("assess", "--roads"),
        ("metagame", "--drivers"),
        ("metagame", "--natures"),
    ],
)
@pytest.mark.parametrize(
    ("value", "words"),
    [
        ("", "names nothing"),
        (" , ", "names nothing"),
        ("R1,,R3", "has an empty name"),
        ("R1,R1", "names R1 more than once"),
    ],
)
def test_an_empty_or_repeated_list_of_names_is_refused_not_replaced_by_the_default(
    command, option, value, words, tmp_path, capsys
):
    line = _refused(_argv(command, tmp_path, option, value), capsys)
    assert f"argument {option}: {words}" in line
    assert _written(tmp_path) == []


def test_a_meta_game_of_one_game_a_pair_is_estimated_without_standard_errors(tmp_path, capsys):
    out = tmp_path / "m.csv"
    assert main(["metagame", "R1", "--games", "1", "--steps", "5", "--out", str(out)]) == 0
    assert "no standard errors" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]


@pytest.mark.parametrize(
    ("out", "words"),
    [(".", "is a directory"), ("missing/m.csv", "does not exist"), ("m.npz", "name it *.csv")],
)
def test_the_meta_game_file_is_checked_before_the_estimate(
    out, words, tmp_path, capsys, monkeypatch
):
    import nature_game.policies.metagame

    monkeypatch.setattr(
        nature_game.policies.metagame, "estimate", lambda *a, **k: pytest.fail("estimated")
    )
    line = _refused(["metagame", "R1", "--out", str(tmp_path / out)], capsys)
    assert "argument --out" in line and words in line
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("command", ["reproduce", "compose", "assess", "claims"])
@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--regions", "alone", "--regions must be one of in-context, isolated, not 'alone'"),
        ("--mode", "blend", "--mode must be one of switch, mixture, not 'blend'"),
    ],
)
def test_the_composites_options_refuse_an_unknown_value_in_one_line(
    command, option, value, words, tmp_path, capsys
):
    line = _refused(_argv(command, tmp_path, option, value), capsys)
    assert words in line
    assert _written(tmp_path) == []
