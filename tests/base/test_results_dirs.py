"""Results directories: committed whole, the user's files kept, checked first, locked, resumed
only from sound parts, cleaned of what killed runs left (``nature_game.base.rundir``).

The reproduce runs are ``runs_support.TINY`` reusing one library (about 2 s each).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time

import pandas as pd
import pyarrow.parquet as pq
import pytest
from runs_support import TINY, payoff_file, run_state, same_run, tables, tournament

from analysis.tournaments.run import run_tournament
from analysis.tournaments.store import ResultsDirectoryError
from nature_game.cli import main
from nature_game.learning.pipeline import reproduce


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A finished tiny run (seed 0): its library and demonstrations are reused."""
    out = tmp_path_factory.mktemp("base") / "run"
    reproduce(out, TINY)
    return out


@pytest.fixture(scope="module")
def reuse(base):
    return {
        "primitives": base / "primitives",
        "demonstrations": base / "demonstrations.parquet",
    }


@pytest.fixture
def payoffs(tmp_path):
    return payoff_file(tmp_path / "g86.csv")


def listing(directory) -> dict[str, int]:
    """Every entry under ``directory`` with its inode (a replaced file has another)."""
    return {str(path.relative_to(directory)): path.lstat().st_ino for path in directory.rglob("*")}


def snapshot(directory) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in directory.rglob("*") if p.is_file()
    }


# -- the commit: a symlinked --out, --out ., the user's files ---------------------------------


def test_reproduce_into_a_symlinked_out_writes_the_run_through_the_link(base, reuse, tmp_path):
    real, link = tmp_path / "real", tmp_path / "link"
    real.mkdir()
    link.symlink_to(real)
    assert reproduce(link, TINY, **reuse) == link
    assert link.is_symlink() and link.resolve() == real.resolve()
    assert same_run(run_state(real), run_state(base))
    reproduce(link, TINY.replace(seed=1), force=True, **reuse)  # and again, replacing it
    assert link.is_symlink() and run_state(real)["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]  # nothing left over


def test_reproduce_out_dot_inside_a_finished_run_replaces_it_where_the_shell_is(
    base, reuse, tmp_path, monkeypatch
):
    run = tmp_path / "run"
    shutil.copytree(base, run)
    (run / "notes.txt").write_text("mine")
    inode = run.stat().st_ino
    monkeypatch.chdir(run)
    reproduce(".", TINY.replace(seed=1), force=True, **reuse)
    # the directory the shell is in holds the new run: the same directory, not a deleted one
    assert os.stat(".").st_ino == inode == run.stat().st_ino
    assert run_state(run)["seed"] == 1
    assert (run / "notes.txt").read_text() == "mine"
    assert not [p for p in run.rglob("*") if "staging" in p.name or p.name.startswith("old-")]


def test_reproduce_out_dot_in_an_empty_directory_writes_the_run_there(
    base, reuse, tmp_path, monkeypatch
):
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    reproduce(".", TINY, **reuse)
    assert same_run(run_state(empty), run_state(base))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


def test_force_keeps_the_files_the_project_did_not_write(base, reuse, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(base, run)
    (run / "notes.txt").write_text("mine")
    (run / "drafts").mkdir()
    (run / "drafts" / "figure.svg").write_text("<svg/>")
    before = listing(run)
    reproduce(run, TINY.replace(seed=1), force=True, **reuse)
    assert run_state(run)["seed"] == 1
    assert (run / "notes.txt").read_text() == "mine"
    assert (run / "drafts" / "figure.svg").read_text() == "<svg/>"
    # the very same file, linked into the new run, never copied nor missing
    assert (run / "notes.txt").stat().st_ino == before["notes.txt"]
    assert (run / "drafts" / "figure.svg").stat().st_ino == before["drafts/figure.svg"]


def test_force_refuses_a_users_file_under_a_name_the_run_writes(base, reuse, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(base, run)  # its record lists what the run wrote: no report (no finish)
    (run / "report.md").write_text("my own report")
    before = snapshot(run)
    arguments = ["reproduce", "--out", str(run), "--quick", "--force", "--no-progress"]
    assert main([*arguments, "--primitives", str(reuse["primitives"])]) == 2
    error = capsys.readouterr().err.strip()
    assert error == (
        f"nature-game: error: {run / 'report.md'} was not written by nature-game, but a run "
        "writes that name: move it away, or choose another --out"
    )
    assert snapshot(run) == before


def test_without_renameat2_a_commit_moves_the_entries_in_place(base, reuse, tmp_path, monkeypatch):
    """The fallback (another system, a network file system): journaled moves, in place."""
    from nature_game.base import rundir

    monkeypatch.setattr(rundir, "_EXCHANGE_WORKS", {})
    monkeypatch.setattr(rundir, "_renameat2", lambda: None)
    run = tmp_path / "run"
    shutil.copytree(base, run)
    (run / "notes.txt").write_text("mine")
    inode = run.stat().st_ino
    reproduce(run, TINY.replace(seed=1), force=True, **reuse)
    assert run.stat().st_ino == inode and run_state(run)["seed"] == 1
    assert (run / "notes.txt").read_text() == "mine"
    assert sorted(os.listdir(run / ".nature-game")) == ["files.json", "lock"]
    assert not list(tmp_path.glob(".run.partial-*"))


# -- checked before anything is computed or touched ---------------------------------------------


def _never(*args, **kwargs):
    raise AssertionError("computed before --out was checked")


@pytest.mark.parametrize("command", ["compose", "assess"])
def test_compose_and_assess_refuse_an_occupied_out_before_computing(
    base, tmp_path, monkeypatch, capsys, command
):
    import nature_game.learning.pipeline as pipeline

    monkeypatch.setattr(pipeline, "compose_roads", _never)
    occupied = tmp_path / "occupied"
    occupied.mkdir()
    (occupied / "thesis.tex").write_text("precious")
    road = ["fig4"] if command == "compose" else ["--roads", "a"]
    arguments = [command, *road, "--primitives", str(base / "primitives"), "--quick"]
    assert main([*arguments, "--out", str(occupied), "--force", "--no-progress"]) == 2
    what = {"compose": "composition", "assess": "assessment"}[command]
    assert f"{occupied} is not empty and holds no nature-game {what}" in capsys.readouterr().err
    assert os.listdir(occupied) == ["thesis.tex"]


def test_compose_force_does_not_replace_a_reproduce_run_that_holds_a_composition(
    base, tmp_path, capsys
):
    run = tmp_path / "run"
    shutil.copytree(base, run)  # it holds composition.parquet, compose's marker, among the rest
    before = snapshot(run)
    arguments = ["compose", "fig4", "--primitives", str(base / "primitives"), "--quick"]
    assert main([*arguments, "--iterations", "2", "--out", str(run), "--force"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"nature-game: error: {run} holds a nature-game run, not a composition: choose another "
        "--out (--force only replaces an earlier composition)"
    )
    assert snapshot(run) == before


def test_a_forced_tournament_whose_learner_is_refused_at_play_leaves_the_old_one(
    payoffs, tmp_path, capsys
):
    out = tmp_path / "t"
    common = ["--payoffs", str(payoffs), "--out", str(out), "--iterations", "40"]
    assert main(["tournament", *common, "--seeds", "1", "--no-report", "--no-progress"]) == 0
    before = snapshot(out)
    capsys.readouterr()
    for command in (
        ["tournament", *common, "--drivers", "hedge,hedge(eta=-1)", "--no-report", "--no-progress"],
        ["selfplay", *common, "--driver", "hedge", "--nature", "hedge(eta=-1)"],
    ):
        assert main([*command, "--force"]) == 2
        error = capsys.readouterr().err.strip()
        assert "\n" not in error and "entrant 'hedge(eta=-1)'" in error, error
        assert "eta must be positive" in error
        assert snapshot(out) == before


# -- one run per directory ----------------------------------------------------------------------


def test_a_second_run_on_a_directory_in_use_is_refused_naming_the_holder_until_it_dies(
    payoffs, tmp_path, capsys
):
    out = tmp_path / "t"
    arguments = ["tournament", "--payoffs", str(payoffs), "--out", str(out), "--seeds", "1"]
    arguments += ["--drivers", "hedge,exp3", "--natures", "hedge,exp3", "--batch", "1"]
    arguments += ["--no-report", "--no-progress"]
    first = subprocess.Popen(
        [sys.executable, "-m", "nature_game.cli", *arguments, "--iterations", "1000000"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "parts").is_dir() and time.monotonic() < deadline:
            assert first.poll() is None, "the first tournament ended before the second began"
            time.sleep(0.05)
        assert main([*arguments, "--iterations", "40", "--force"]) == 2
        error = capsys.readouterr().err.strip()
        assert error.startswith(
            f"nature-game: error: {out} is in use by another nature-game run (pid {first.pid} "
            f"on {socket.gethostname()}, since "
        ), error
        assert "\n" not in error
    finally:
        first.kill()  # SIGKILL: its lock file and its holder file stay behind
        first.wait()
    assert (out / ".nature-game" / "holder.json").is_file()
    assert main([*arguments, "--iterations", "40", "--force"]) == 0  # a dead holder's lock
    assert json.loads((out / "tournament.json").read_text())["complete"] is True


# -- resume checks the parts ----------------------------------------------------------------


def _finished(payoffs, out):
    small = tournament(payoffs, seeds=1)  # 16 matches, in 2 units
    run_tournament(small, out)
    return small


def test_resume_refuses_a_part_with_flipped_bits(payoffs, tmp_path):
    out = tmp_path / "t"
    small = _finished(payoffs, out)
    part = out / "parts" / "00001.log.parquet"
    column = pq.ParquetFile(part).metadata.row_group(0)
    values = next(
        column.column(i)
        for i in range(column.num_columns)
        if column.column(i).path_in_schema == "value"
    )
    data = bytearray(part.read_bytes())
    data[values.data_page_offset + values.total_compressed_size - 9] ^= 0x04  # one float's bit
    part.write_bytes(bytes(data))
    before = snapshot(out)
    with pytest.raises(ResultsDirectoryError, match=r"00001\.log\.parquet: the unit's log cannot"):
        run_tournament(small, out, resume=True)
    assert snapshot(out) == before


def test_resume_refuses_an_empty_log_part(payoffs, tmp_path):
    out = tmp_path / "t"
    small = _finished(payoffs, out)
    part = out / "parts" / "00000.log.parquet"
    pd.read_parquet(part).iloc[:0].to_parquet(part, index=False)
    before = snapshot(out)
    with pytest.raises(
        ResultsDirectoryError,
        match=r"00000\.log\.parquet: 0 rows, not the 32 of unit 0 \(4 for each of its 8 "
        r"matches\); nothing was changed \(delete parts/00000\.\* to play that unit again\)",
    ):
        run_tournament(small, out, resume=True)
    assert snapshot(out) == before


# -- leftovers ----------------------------------------------------------------------------------


def test_the_leftovers_of_killed_runs_are_cleaned_up_and_never_taken_for_results(
    base, reuse, payoffs, tmp_path
):
    run = tmp_path / "run"
    for name in (".run.partial-4242", ".run.partial-4243-0a1b2c3d"):  # a killed run's staging
        (tmp_path / name).mkdir()
        (tmp_path / name / "run.json").write_text("{}")
    reproduce(run, TINY, **reuse)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g86.csv", "run"]
    # a tournament killed while writing its manifest left only a temporary file
    out = tmp_path / "t"
    out.mkdir()
    (out / ".tournament.json.4242.tmp").write_text("{")
    small = tournament(payoffs, seeds=1)
    run_tournament(small, out)  # an empty directory, not "another's"
    (out / ".summary.parquet.4242.tmp").write_bytes(b"PAR1")
    (out / "parts" / ".00001.log.parquet.4242.tmp").write_bytes(b"PAR1")
    (out / "summary.parquet").unlink()
    run_tournament(small, out, resume=True)
    assert not list(out.rglob("*.tmp"))
    assert set(tables(out)) == {f"{t}.parquet" for t in ("summary", "log", "strategies")} | {
        "leaderboard.parquet",
        "games.parquet",
    }


# -- report ---------------------------------------------------------------------------------


def test_report_refuses_a_directory_that_holds_no_run(tmp_path, capsys):
    empty, unrelated = tmp_path / "empty", tmp_path / "unrelated"
    empty.mkdir()
    unrelated.mkdir()
    (unrelated / "notes.txt").write_text("mine")
    for directory in (empty, unrelated):
        before = listing(directory)
        assert main(["report", str(directory)]) == 2
        error = capsys.readouterr().err.strip()
        assert error.startswith(
            f"nature-game: error: {directory} holds no nature-game run (neither a reproduce "
            "run nor a tournament"
        )
        assert "\n" not in error and listing(directory) == before
