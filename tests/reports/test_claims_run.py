"""The claims run (analysis.reports.claims_run): seeds and generated roads, reused, resumed,
refused, and the same wherever its seeds run. On the tiny pipeline and three generated roads."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from runs_support import TINY, same_tables, tables

import scenarios
from analysis.reports import claims_run
from analysis.reports.claims import JUDGED_COLUMNS, STATEMENTS, judge_claims
from analysis.reports.claims_run import (
    claims_markdown,
    generated_roads,
    main,
    read_claims,
    run_claims,
)
from analysis.tournaments.run import SchedulerError
from nature_game.base.errors import ParameterError, UnknownNameError
from nature_game.base.rundir import ResultsDirectoryError
from nature_game.learning.pipeline import reproduce

ROADS = ("gen-0-2", "gen-1-3", "gen-4-6")  # gen-4-6 is long (six regions, as j)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """Two seeds of the tiny pipeline and three generated roads: the claims and their DIR."""
    out = tmp_path_factory.mktemp("claims") / "claims"
    return run_claims(out, TINY, 2, roads=ROADS), out


def _calls(monkeypatch, *, fail_at: int | None = None, runs: list | None = None) -> list[int]:
    """The seeds whose task runs from now on (raising Ctrl-C at call ``fail_at``); ``runs``
    gets whether each task makes its seed's run (or reuses it)."""
    seen: list[int] = []
    task = claims_run._seed_task

    def counted(one):
        seen.append(one.settings.seed)
        if runs is not None:
            runs.append(one.library is None)
        if fail_at is not None and len(seen) == fail_at:
            raise KeyboardInterrupt
        return task(one)

    monkeypatch.setattr(claims_run, "_seed_task", counted)
    return seen


def test_the_directory_holds_each_seeds_run_and_the_claims(finished, tmp_path):
    claims, out = finished
    manifest = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert manifest["complete"] and manifest["seeds"] == [0, 1]
    assert manifest["roads"] == list(ROADS) and manifest["settings"] == TINY.as_dict()
    pd.testing.assert_frame_equal(read_claims(out), claims)
    assert tuple(claims.columns) == JUDGED_COLUMNS and set(claims["seeds"]) == {2}
    # seed 1's run is the one reproduce makes with seed 1
    alone = reproduce(tmp_path / "seed1", TINY.replace(seed=1))
    assert same_tables(tables(out / "seeds" / "1"), tables(alone))
    # figure 7 is judged on the paper's roads and the generated ones, the others are not
    figure7 = claims[claims["figure"] == "7"]
    below = figure7[figure7["claim"] == STATEMENTS["below average"]]
    assert below["road"].tolist() == [*"abcdefghijk", *ROADS]
    assert figure7[figure7["claim"] == STATEMENTS["best"]]["road"].tolist() == ["j", "k", "gen-4-6"]
    assert not claims.loc[claims["figure"] == "8", "road"].str.startswith("gen-").any()
    # the table is the judgement of the tables on disk
    runs = [claims_run._tables(out, seed) for seed in (0, 1)]
    pd.testing.assert_frame_equal(judge_claims(runs), claims)


def test_a_finished_run_is_reused_and_not_recomputed(finished, monkeypatch):
    claims, out = finished
    before = {p: p.stat().st_mtime_ns for p in (out / "seeds").rglob("*.parquet")}
    calls = _calls(monkeypatch)
    again = run_claims(out, TINY, 2, roads=ROADS)
    assert calls == []
    pd.testing.assert_frame_equal(again, claims)
    assert {p: p.stat().st_mtime_ns for p in (out / "seeds").rglob("*.parquet")} == before


def test_an_interrupted_run_keeps_its_finished_seeds_and_goes_on(finished, tmp_path, monkeypatch):
    """Ctrl-C during seed 2 loses nothing: seeds 0 and 1 stay, the manifest says unfinished
    and there is no claims table; run again, only seed 2 is computed."""
    claims, out = finished
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    calls = _calls(monkeypatch, fail_at=1)
    with pytest.raises(KeyboardInterrupt):
        run_claims(copy, TINY, 3, roads=ROADS)
    assert calls == [2]
    assert not json.loads((copy / "claims.json").read_text(encoding="utf-8"))["complete"]
    assert not (copy / "claims.parquet").exists()
    assert same_tables(tables(copy / "seeds" / "0"), tables(out / "seeds" / "0"))
    with pytest.raises(ResultsDirectoryError, match="no finished claims run"):
        read_claims(copy)
    monkeypatch.undo()
    more = run_claims(copy, TINY, 3, roads=ROADS)
    assert set(more["seeds"]) == {3}
    assert sorted(p.name for p in (copy / "seeds").iterdir()) == ["0", "1", "2"]


def test_a_run_not_learned_from_its_own_demonstrations_is_not_trusted(
    finished, tmp_path, monkeypatch
):
    """A seed's run made with --primitives, another killed before its commit (its staging
    directory left, and nothing in its place): both are computed again."""
    _, out = finished
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    run = copy / "seeds" / "0" / "run.json"
    data = json.loads(run.read_text(encoding="utf-8"))
    run.write_text(json.dumps({**data, "primitives_from": "elsewhere"}), encoding="utf-8")
    staging = copy / "seeds" / ".1.partial-1-abcd"
    (copy / "seeds" / "1").rename(staging)
    (staging / "assessment.parquet").unlink()
    calls = _calls(monkeypatch)
    run_claims(copy, TINY, 2, roads=ROADS)
    assert sorted(calls) == [0, 1]
    assert same_tables(tables(copy / "seeds" / "1"), tables(out / "seeds" / "1"))
    assert not staging.exists()


def test_generated_roads_drawn_otherwise_are_composed_again(finished, tmp_path, monkeypatch):
    """A generated road is known by its name; if the same name draws other cells (another
    flip probability), the seed's generated roads are made again, on the run kept."""
    _, out = finished
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    monkeypatch.setattr(scenarios, "FLIP_PROBABILITY", 0.3)
    runs: list[bool] = []
    calls = _calls(monkeypatch, runs=runs)
    run_claims(copy, TINY, 1, roads=ROADS)
    assert calls == [0] and runs == [False]
    assert same_tables(tables(copy / "seeds" / "0"), tables(out / "seeds" / "0"))


def test_the_claims_of_other_settings_are_refused_unless_forced(finished, tmp_path, monkeypatch):
    _, out = finished
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    with pytest.raises(ResultsDirectoryError) as caught:
        run_claims(out, TINY.replace(compose_iterations=3), 2, roads=ROADS)
    message = str(caught.value)
    assert "\n" not in message
    assert message == (
        f"{out} holds the claims of other settings (compose_iterations 2 there, 3 here): use "
        "--force to replace them, or choose another --out"
    )
    with pytest.raises(ResultsDirectoryError, match="other generated roads"):
        run_claims(out, TINY, 2, roads=ROADS[:2])
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    calls = _calls(monkeypatch)
    other = TINY.replace(compose_iterations=3)
    forced = run_claims(copy, other, 1, roads=ROADS[:1], force=True)
    assert calls == [0]  # seed 0's run was of other settings: made again
    assert set(forced["seeds"]) == {1}
    manifest = json.loads((copy / "claims.json").read_text(encoding="utf-8"))
    assert manifest["roads"] == [ROADS[0]] and manifest["complete"]
    assert manifest["settings"] == other.as_dict()


@pytest.mark.parametrize(
    ("arguments", "error", "message"),
    [
        ({"seeds": 0}, ParameterError, "the number of seeds must be at least 1, not 0"),
        ({"jobs": 0}, ParameterError, "the number of jobs must be at least 1, not 0"),
        ({"roads": ["nowhere"]}, UnknownNameError, "unknown road (or road file) 'nowhere'"),
        ({"scheduler": "not an address"}, SchedulerError, "is not the address of a Dask"),
    ],
)
def test_bad_arguments_are_refused_before_anything_is_written(tmp_path, arguments, error, message):
    out = tmp_path / "claims"
    options = {"seeds": 1, **arguments}
    with pytest.raises(error) as caught:
        run_claims(out, TINY, options.pop("seeds"), **options)
    assert message in str(caught.value) and "\n" not in str(caught.value)
    assert not out.exists()


def test_a_directory_of_something_else_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(ResultsDirectoryError, match="holds no nature-game claims run"):
        run_claims(tmp_path, TINY, 1, roads=ROADS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_the_seeds_on_a_dask_cluster_give_the_same_claims(finished, tmp_path):
    import distributed  # the test extra installs it (nature-game[cluster])

    claims, out = finished
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=":0", processes=True
    ) as cluster:
        dask = run_claims(
            tmp_path / "dask", TINY, 2, roads=ROADS, scheduler=cluster.scheduler_address
        )
    pd.testing.assert_frame_equal(dask, claims, check_exact=True)
    for seed in ("0", "1"):
        assert same_tables(tables(tmp_path / "dask" / "seeds" / seed), tables(out / "seeds" / seed))


def test_the_generated_roads_come_from_the_master_seed():
    assert generated_roads(0) == tuple(f"gen-{k}-{2 + k % 5}" for k in range(20))
    assert generated_roads(1)[0] == "gen-20-2"
    assert sum(road.endswith("-6") for road in generated_roads(3)) == 4  # four long ones
    assert not set(generated_roads(0)) & set(generated_roads(1))


def test_the_markdown_of_the_claims(finished, capsys):
    claims, out = finished
    text = claims_markdown(claims)
    assert "| figure | claim | roads | holds | fails | undecided |" in text
    assert "| figure | claim | road | region | seeds | estimate | ci_low | ci_high |" in text
    assert "&lt;NA&gt;" not in text and "| generated |" in text
    assert main([str(out)]) == 0
    assert capsys.readouterr().out == text
    assert main([str(Path(out) / "nowhere")]) == 2
    assert "holds no finished claims run" in capsys.readouterr().err
