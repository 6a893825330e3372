"""The report of a tournament or self-play run (analysis.reports.tournament) and its figures
(analysis.reports.learning_plots), on small real tournaments played with run_tournament."""

from __future__ import annotations

import base64
import itertools
import json
import re
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
import seaborn as sns
from matplotlib.axes import Axes
from matplotlib.colors import to_hex
from support import ROOT
from test_report import assert_real_image, decode_image, read_page, table_named, write_tables

from analysis.equilibrium import nash_conv, nash_equilibria, solve_zero_sum
from analysis.reports.document import ReportError
from analysis.reports.learning_plots import (
    SIDE_COLOURS,
    exploitability_plot,
    game_heatmap,
    leaderboard_plot,
    pairing_heatmap,
    regret_plot,
    side_curves,
    strategy_plot,
    value_plot,
)
from analysis.reports.reproduce import write_report
from analysis.reports.tournament import (
    shown_matches,
    solve_game,
    strategy_table,
    write_tournament_report,
)
from analysis.stats import confidence_interval
from analysis.tournaments.leaderboard import payoff_table
from analysis.tournaments.run import run_tournament
from analysis.tournaments.spec import GameSource, Tournament
from analysis.tournaments.store import ResultsDirectoryError, load_tournament

A = np.random.default_rng(86).random((8, 6))
#: A general-sum 4 x 3 game with three equilibria (nashpy's vertex enumeration finds them all).
GENERAL = np.stack(
    [np.random.default_rng(6).random((4, 3)), np.random.default_rng(106).random((4, 3))]
)
T = 200
DRIVERS = ("hedge", "regret_matching", "exp3", "row_2")
NATURES = ("hedge", "fictitious_play", "col_2")
#: The learner entrants of the payoff tournament, as the strategy table's columns.
LEARNERS = ["hedge", "regret_matching", "exp3", "fictitious_play"]
#: Every entrant, as the curves' panels: drivers first, then the natures not yet listed.
PANELS = ["hedge", "regret_matching", "exp3", "row_2", "fictitious_play", "col_2"]
FIGURE_KINDS = [
    "game",
    "pairings",
    "regret",
    "exploitability",
    "value",
    "strategies_driver",
    "strategies_nature",
]
SCENARIO_H3 = [
    "The game",
    "Equilibrium and the learners' final strategies",
    "Pairings",
    "Regret",
    "Exploitability",
    "Game value",
    "Strategies over time",
]


# --- real tournaments ----------------------------------------------------------------------------


def played(out: Path, scenarios: tuple[GameSource, ...], **settings) -> Path:
    """``out``, where run_tournament has played the tournament of ``settings``."""
    run_tournament(Tournament(scenarios=scenarios, **settings), out)
    return out


def payoff_file(directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "g86.csv"
    np.savetxt(path, A, delimiter=",")
    return path


def payoff_tournament(directory: Path) -> Path:
    """Four drivers (one a fixed strategy) against three natures on a zero-sum and a
    general-sum payoff file, two seeds."""
    general = directory / "gs.npz"
    zero_sum = payoff_file(directory)
    np.savez(general, A=GENERAL[0], B=GENERAL[1])
    scenarios = (GameSource("payoffs", str(zero_sum)), GameSource("payoffs", str(general)))
    return played(
        directory / "results",
        scenarios,
        drivers=DRIVERS,
        natures=NATURES,
        iterations=T,
        seeds=2,
        log_every=20,
    )


def road_tournament(directory: Path) -> Path:
    """Road R3's meta-game (a quick estimate): hedge and the expert against exp3 and two_cars."""
    road = (GameSource("metagame", "R3", games=16, steps=30),)
    return played(
        directory / "road",
        road,
        drivers=("hedge", "expert"),
        natures=("exp3", "two_cars"),
        iterations=150,
        seeds=2,
        log_every=10,
    )


def selfplay_run(directory: Path) -> Path:
    scenario = (GameSource("payoffs", str(payoff_file(directory))),)
    return played(
        directory / "selfplay",
        scenario,
        drivers=("hedge",),
        natures=("regret_matching",),
        iterations=T,
        seeds=1,
        log_every=4,
        kind="self-play",
    )


@pytest.fixture(scope="module")
def payoffs(tmp_path_factory) -> Path:
    plt.close("all")
    directory = payoff_tournament(tmp_path_factory.mktemp("tournament"))
    write_report(directory)
    return directory


@pytest.fixture(scope="module")
def road(tmp_path_factory) -> Path:
    directory = road_tournament(tmp_path_factory.mktemp("road"))
    write_report(directory)
    return directory


@pytest.fixture(scope="module")
def selfplay(tmp_path_factory) -> Path:
    directory = selfplay_run(tmp_path_factory.mktemp("selfplay"))
    write_report(directory)
    return directory


# --- reading the report back -----------------------------------------------------------------


def figure_names(directory: Path) -> list[str]:
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    return re.findall(r"!\[[^\]]*\]\(figures/([^)]+)\.png\)", markdown)


def expected_final(directory: Path, scenario: str, side: str, entrant: str) -> pd.Series:
    """An entrant's mean final average strategy on a side, straight from the Parquet files."""
    summary = pd.read_parquet(directory / "summary.parquet")
    strategies = pd.read_parquet(directory / "strategies.parquet")
    mine = summary[(summary["scenario"] == scenario) & (summary[side] == entrant)]["match"]
    rows = strategies[
        strategies["match"].isin(mine)
        & (strategies["t"] == T)
        & (strategies["player"].astype(str) == side)
    ]
    assert rows["match"].nunique() == len(mine) > 0
    return rows.groupby(rows["strategy"].astype(str), sort=False)["average"].mean()


def shown(value: float) -> str:
    return f"{value:.4f}"


# --- the tournament's report -----------------------------------------------------------------


def test_every_section_and_figure_is_there(payoffs):
    page = read_page(payoffs / "report.html")
    assert page.heading_texts("h1") == ["nature-game: tournament report"]
    assert page.heading_texts("h2") == ["Run", "Leaderboard", "Scenario g86", "Scenario gs"]
    assert page.heading_texts("h3") == [
        "Scenario g86",
        "Scenario gs",
        *SCENARIO_H3,
        *SCENARIO_H3,
    ]
    expected = [f"leaderboard_{s}" for s in ("g86", "gs")] + [
        f"{kind}_{s}" for s in ("g86", "gs") for kind in FIGURE_KINDS
    ]
    assert sorted(figure_names(payoffs)) == sorted(expected)
    assert [image["alt"] for image in page.images] == figure_names(payoffs)
    for image in page.images:
        assert_real_image(decode_image(image["src"]))
    # run (1), per scenario: two leaderboard tables and the strategy table
    assert page.tables == 1 + 2 * 3
    assert "The tournament in `results`" in (payoffs / "report.md").read_text(encoding="utf-8")


def test_the_markdown_figures_are_the_html_figures(payoffs):
    embedded = [
        base64.b64decode(image["src"].split(",", 1)[1])
        for image in read_page(payoffs / "report.html").images
    ]
    files = [(payoffs / "figures" / f"{name}.png").read_bytes() for name in figure_names(payoffs)]
    assert embedded == files
    assert sorted(p.stem for p in (payoffs / "figures").glob("*.png")) == sorted(
        figure_names(payoffs)
    )
    assert plt.get_fignums() == []  # every figure was closed once encoded


def test_the_run_table_describes_what_was_played(payoffs):
    run = table_named(payoffs, "What was played").set_index("setting")["value"]
    assert run["kind"] == "tournament"
    assert run["driver entrants"] == "hedge, regret_matching, exp3, row_2 (fixed strategy)"
    assert run["nature entrants"] == "hedge, fictitious_play, col_2 (fixed strategy)"
    assert (
        run["scenario 1"].startswith("g86: the payoff file")
        and "(8 × 6, zero-sum)" in run["scenario 1"]
    )
    assert "(4 × 3, general-sum)" in run["scenario 2"]
    assert (run["iterations (T)"], run["logged every"]) == ("200", "20 rounds, and the last")
    assert run["seeds (repetitions of every pairing)"] == "2" and run["master seed"] == "0"
    assert run["feedback"].startswith("expected")
    assert run["matches"].startswith("48 (2 scenario(s) × 2 seed(s) × 4 driver(s) × 3 nature(s))")


def test_the_leaderboard_tables_are_the_leaderboards(payoffs):
    board = pd.read_parquet(payoffs / "leaderboard.parquet")
    for scenario in ("g86", "gs"):
        for role in ("driver", "nature"):
            table = table_named(payoffs, f"{scenario}: the {role} entrants, best first")
            rows = board[(board["scenario"] == scenario) & (board["role"] == role)]
            rows = rows.sort_values("rank")
            assert table["rank"].tolist() == [str(r) for r in range(1, len(rows) + 1)]
            assert table["learner"].tolist() == rows["learner"].tolist()
            scores = [
                f"{shown(s)} ± {shown(high - s)}"
                for s, high in zip(rows["score"], rows["ci_high"], strict=True)
            ]
            assert table["score ± 95% CI"].tolist() == scores
            assert table["regret"].tolist() == [shown(v) for v in rows["regret"]]
            assert table["NashConv"].tolist() == [shown(v) for v in rows["nash_conv"]]
            assert table["matches"].tolist() == [
                str(len(NATURES if role == "driver" else DRIVERS) * 2)
            ] * len(rows)


def test_the_equilibrium_column_is_the_lp_solution(payoffs):
    table = table_named(payoffs, "g86: the equilibrium's probability")
    equilibrium = solve_zero_sum(A)
    assert table["player"].tolist() == ["driver"] * 8 + ["nature"] * 6
    assert table["strategy"].tolist() == [f"row_{i}" for i in range(8)] + [
        f"col_{j}" for j in range(6)
    ]
    probabilities = np.concatenate([equilibrium.row, equilibrium.col])
    assert table["equilibrium"].tolist() == [shown(max(p, 0.0) + 0.0) for p in probabilities]
    result = load_tournament(payoffs)
    solved = solve_game(result.games["g86"])
    numbers = strategy_table(result, "g86", solved)
    np.testing.assert_allclose(numbers["equilibrium"], probabilities, atol=1e-12)
    assert f"Its value (the driver's payoff) is {shown(equilibrium.value)}." in (
        payoffs / "report.md"
    ).read_text(encoding="utf-8")


def test_the_learner_columns_are_the_mean_final_average_strategies(payoffs):
    result = load_tournament(payoffs)
    for scenario, (m, n) in (("g86", (8, 6)), ("gs", (4, 3))):
        numbers = strategy_table(result, scenario, solve_game(result.games[scenario]))
        assert list(numbers.columns) == ["player", "strategy", "equilibrium", *LEARNERS]
        table = table_named(payoffs, f"{scenario}: the equilibrium's probability")
        for learner in LEARNERS:
            for side, rows in (("driver", slice(0, m)), ("nature", slice(m, m + n))):
                column = numbers[learner].iloc[rows]
                if learner not in (DRIVERS if side == "driver" else NATURES):
                    assert column.isna().all() and (table[learner].iloc[rows] == "—").all()
                    continue
                expected = expected_final(payoffs, scenario, side, learner)
                strategies = numbers["strategy"].iloc[rows]
                np.testing.assert_allclose(column, expected[strategies].to_numpy(), rtol=1e-12)
                assert table[learner].iloc[rows].tolist() == [shown(v) for v in column]
                assert column.sum() == pytest.approx(1.0)


def test_a_general_sum_game_shows_nashpys_equilibrium(payoffs):
    result = load_tournament(payoffs)
    game = result.games["gs"]
    assert not game.is_zero_sum
    solved = solve_game(game)
    found = nash_equilibria(game)
    assert solved.count == len(found) == 3 and not solved.zero_sum
    np.testing.assert_array_equal(solved.equilibrium.row, found[0].row)
    assert nash_conv(
        game, solved.equilibrium.row, solved.equilibrium.col
    ).nash_conv == pytest.approx(0.0, abs=1e-9)
    markdown = (payoffs / "report.md").read_text(encoding="utf-8")
    assert (
        "general-sum: the equilibrium shown is the first of 3 that nashpy's vertex enumeration"
        in markdown
    )
    table = table_named(payoffs, "gs: the equilibrium's probability")
    expected = np.concatenate([found[0].row, found[0].col])
    assert table["equilibrium"].tolist() == [shown(max(p, 0.0) + 0.0) for p in expected]


def test_the_strategy_figures_show_seed_0_against_the_first_entrants(payoffs):
    result = load_tournament(payoffs)
    summary = pd.read_parquet(payoffs / "summary.parquet")
    seed_0 = summary[(summary["scenario"] == "g86") & (summary["seed"] == 0)]
    drivers = seed_0[(seed_0["nature"] == "hedge") & seed_0["driver"].isin(LEARNERS)]
    natures = seed_0[(seed_0["driver"] == "hedge") & seed_0["nature"].isin(LEARNERS)]
    assert drivers["driver"].tolist() == ["hedge", "regret_matching", "exp3"]  # not row_2
    assert natures["nature"].tolist() == ["hedge", "fictitious_play"]  # not col_2
    assert shown_matches(result, "g86", "driver") == drivers["match"].tolist()
    assert shown_matches(result, "g86", "nature") == natures["match"].tolist()
    grid = strategy_plot(result.strategies, drivers["match"], "driver")
    assert list(grid.axes_dict) == [
        "hedge vs hedge, seed 0",
        "regret_matching vs hedge, seed 0",
        "exp3 vs hedge, seed 0",
    ]
    for ax in grid.axes.flat:
        assert len(ax.get_lines()) == 8  # one per driver strategy
    plt.close(grid.figure)
    markdown = (payoffs / "report.md").read_text(encoding="utf-8")
    for side, other in (("driver", "nature"), ("nature", "driver")):
        caption = f"every {side} learner's average strategy against the {other} entrant hedge"
        assert f"{caption} (seed 0)" in markdown


def test_the_report_takes_a_name(road, tmp_path, figures_not_drawn):
    copy = copy_of(road, tmp_path)
    assert write_report(copy, name="the final one") == copy / "report.html"
    assert "The tournament in `the final one`" in (copy / "report.md").read_text(encoding="utf-8")
    reproduce = write_tables(tmp_path / "run")
    write_report(reproduce, name="quick")
    assert "the results in `quick`." in (reproduce / "report.md").read_text(encoding="utf-8")


# --- the road tournament and the self-play run ---------------------------------------------------


def test_a_road_tournaments_report(road):
    page = read_page(road / "report.html")
    assert page.heading_texts("h2") == ["Run", "Leaderboard", "Scenario R3"]
    assert sorted(figure_names(road)) == sorted(
        ["leaderboard_R3", *(f"{k}_R3" for k in FIGURE_KINDS)]
    )
    run = table_named(road, "What was played").set_index("setting")["value"]
    assert run["driver entrants"] == "hedge, expert (fixed strategy)"
    assert (
        run["scenario 1"]
        == "R3: road R3's meta-game, estimated from 16 games of 30 steps per pair (2 × 5, zero-sum)"
    )
    result = load_tournament(road)
    game = result.games["R3"]
    table = table_named(road, "R3: the equilibrium's probability")
    equilibrium = solve_zero_sum(game)
    assert table["strategy"].tolist() == [*game.row_names, *game.col_names]
    assert table["equilibrium"].tolist() == [
        shown(max(p, 0.0) + 0.0) for p in np.concatenate([equilibrium.row, equilibrium.col])
    ]
    assert list(table.columns) == ["player", "strategy", "equilibrium", "hedge", "exp3"]
    assert f"the largest standard error {shown(game.standard_errors.max())}" in (
        road / "report.md"
    ).read_text(encoding="utf-8")


def test_the_expert_has_no_regret_so_the_regret_axis_is_symmetric_log(road):
    result = load_tournament(road)
    grid = regret_plot(result.log)
    expert = grid.axes_dict["expert"]
    assert expert.get_yscale() == "symlog"
    (line,) = expert.get_lines()
    np.testing.assert_allclose(line.get_ydata(), 0.0, atol=1e-12)  # a dominant strategy
    plt.close(grid.figure)


def test_the_self_play_report(selfplay):
    page = read_page(selfplay / "report.html")
    assert page.heading_texts("h1") == ["nature-game: self-play report"]
    assert page.heading_texts("h2") == ["Run", "Match", "Scenario g86"]
    assert "Pairings" not in page.heading_texts("h3")
    assert figure_names(selfplay) == [f"{kind}_g86" for kind in FIGURE_KINDS if kind != "pairings"]
    summary = pd.read_parquet(selfplay / "summary.parquet").iloc[0]
    match = table_named(selfplay, "The match at its end").set_index("measure")["value"]
    assert (match["driver"], match["nature"], match["iterations"]) == (
        "hedge",
        "regret_matching",
        str(T),
    )
    assert match["the driver's mean payoff"] == shown(summary["value"])
    assert match["NashConv of the final average strategies"] == shown(summary["nash_conv"])
    assert match["exploitability (NashConv / 2)"] == shown(summary["nash_conv"] / 2)
    table = table_named(selfplay, "g86: the equilibrium's probability")
    assert list(table.columns) == ["player", "strategy", "equilibrium", "hedge", "regret_matching"]
    final = expected_final(selfplay, "g86", "driver", "hedge")
    assert table["hedge"].iloc[:8].tolist() == [
        shown(v) for v in final[[f"row_{i}" for i in range(8)]]
    ]
    assert (table["hedge"].iloc[8:] == "—").all() and (
        table["regret_matching"].iloc[:8] == "—"
    ).all()
    assert "Leaderboard" not in (selfplay / "report.md").read_text(encoding="utf-8")


# --- bad directories -------------------------------------------------------------------------


def copy_of(directory: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(directory, copy, ignore=shutil.ignore_patterns("report.*", "figures"))
    return copy


def set_complete(directory: Path, complete: bool) -> None:
    path = directory / "tournament.json"
    manifest = json.loads(path.read_text(encoding="utf-8"))
    manifest["complete"] = complete
    path.write_text(json.dumps(manifest), encoding="utf-8")


def test_an_unfinished_tournament_is_refused_clearly(road, tmp_path):
    copy = copy_of(road, tmp_path)
    set_complete(copy, False)
    with pytest.raises(
        ReportError,
        match=r"tournament\.json: the tournament in .* is unfinished "
        r"\(8 matches planned\): finish it with --resume",
    ):
        write_report(copy)
    assert not (copy / "report.html").exists()


def test_an_unfinished_self_play_run_says_run_it_again(selfplay, tmp_path):
    copy = copy_of(selfplay, tmp_path)
    set_complete(copy, False)
    with pytest.raises(ReportError, match=r"self-play .* unfinished .*--force"):
        write_tournament_report(copy)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (
            lambda d: (d / "summary.parquet").write_bytes(b"not parquet"),
            r"summary\.parquet: the summary table cannot be read",
        ),
        (lambda d: (d / "games.parquet").unlink(), r"games\.parquet: the games cannot be read"),
        (
            lambda d: (d / "tournament.json").write_text("{", encoding="utf-8"),
            r"tournament\.json: the manifest cannot be read",
        ),
        (
            lambda d: (
                pd.read_parquet(d / "log.parquet")
                .drop(columns="nash_conv")
                .to_parquet(d / "log.parquet")
            ),
            r"log\.parquet: lacks the column\(s\) nash_conv",
        ),
    ],
    ids=["corrupt-summary", "missing-games", "corrupt-manifest", "log-without-a-column"],
)
def test_a_corrupt_tournament_gets_the_stores_error_naming_the_file(
    road, tmp_path, damage, message
):
    copy = copy_of(road, tmp_path)
    damage(copy)
    with pytest.raises(ResultsDirectoryError, match=message):
        write_report(copy)
    assert not (copy / "report.html").exists()


def test_a_missing_directory_is_still_the_reproduce_reports_error(tmp_path):
    with pytest.raises(ReportError, match=r"nowhere does not exist"):
        write_report(tmp_path / "nowhere")


# --- the plot functions ------------------------------------------------------------------------


def line_of(ax: Axes, colour: str):
    found = [
        line
        for line in ax.get_lines()
        if to_hex(line.get_color()) == colour and line.get_linestyle() == "-"
    ]
    assert len(found) == 1
    return found[0]


def test_regret_curves_are_the_mean_over_each_entrants_matches(payoffs):
    log = pd.read_parquet(payoffs / "log.parquet")
    grid = regret_plot(log, "g86")
    assert isinstance(grid, sns.FacetGrid)
    assert list(grid.axes_dict) == PANELS
    played = {
        name: [s for s, entrants in (("driver", DRIVERS), ("nature", NATURES)) if name in entrants]
        for name in PANELS
    }
    for name, ax in grid.axes_dict.items():
        assert ax.get_xscale() == "log" and ax.get_title() == name
        assert len(ax.get_lines()) == len(played[name])
        for side in played[name]:
            rows = log[(log["scenario"] == "g86") & (log[side] == name)]
            expected = rows.groupby("t")[f"{side}_regret"].mean()
            line = line_of(ax, SIDE_COLOURS[side])
            np.testing.assert_array_equal(line.get_xdata(), expected.index.to_numpy())
            np.testing.assert_allclose(line.get_ydata(), expected.to_numpy(), rtol=1e-12)
    plt.close(grid.figure)


def test_exploitability_and_value_curves(payoffs):
    log = pd.read_parquet(payoffs / "log.parquet")
    grid = exploitability_plot(log, "gs")
    rows = log[(log["scenario"] == "gs") & (log["nature"] == "fictitious_play")]
    line = line_of(grid.axes_dict["fictitious_play"], SIDE_COLOURS["nature"])
    np.testing.assert_allclose(
        line.get_ydata(), rows.groupby("t")["exploitability"].mean().to_numpy()
    )
    np.testing.assert_allclose(rows["exploitability"], rows["nash_conv"] / 2)
    plt.close(grid.figure)
    grid = value_plot(log, "g86", equilibrium_value=0.6233)
    for ax in grid.axes.flat:
        dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert len(dashed) == 1 and set(dashed[0].get_ydata()) == {0.6233}
        assert ax.get_yscale() == "linear"
    plt.close(grid.figure)


def synthetic_log(learners: int, matches_per_pair: int = 1) -> pd.DataFrame:
    """Every learner against every learner at t = 1, 10, 100; regret (seed + 1) / sqrt(t)."""
    names = [f"learner_{k}" for k in range(learners)]
    seed, driver, nature, t = (
        axis.ravel()
        for axis in np.meshgrid(range(matches_per_pair), names, names, [1, 10, 100], indexing="ij")
    )
    regret = (seed + 1) / np.sqrt(t.astype(float))
    return pd.DataFrame(
        {"scenario": "s", "seed": seed, "driver": driver, "nature": nature, "t": t}
    ).assign(
        value=0.5,
        driver_regret=regret,
        nature_regret=2 * regret,
        nash_conv=regret,
        exploitability=regret / 2,
    )


def test_eight_learners_per_side_wrap_into_two_rows_of_four():
    grid = regret_plot(synthetic_log(8))
    assert len(grid.axes_dict) == 8
    rows = sorted({round(ax.get_position().y0, 3) for ax in grid.axes.flat})
    columns = sorted({round(ax.get_position().x0, 3) for ax in grid.axes.flat})
    assert (len(rows), len(columns)) == (2, 4)
    assert all(ax.get_yscale() == "log" for ax in grid.axes.flat)
    plt.close(grid.figure)


def test_the_bands_are_student_t_intervals_over_the_matches():
    log = synthetic_log(2, matches_per_pair=3)
    curves = side_curves(log, "regret")
    row = curves[
        (curves["side"] == "nature") & (curves["learner"] == "learner_0") & (curves["t"] == 100)
    ].iloc[0]
    # learner_0 as nature: 2 drivers x 3 seeds; regret 2 (seed + 1) / 10
    values = [2 * (seed + 1) / 10 for seed in range(3) for _ in range(2)]
    mean, half = confidence_interval(values)
    assert row["matches"] == 6
    assert row["mean"] == pytest.approx(mean) and row["half_width"] == pytest.approx(half)
    assert (row["low"], row["high"]) == pytest.approx((mean - half, mean + half))
    single = side_curves(synthetic_log(1), "value")  # one match per curve: no interval
    assert len(single) == 6 and single["half_width"].isna().all()
    assert single["low"].isna().all() and (single["mean"] == 0.5).all()


def test_the_heatmaps_hold_the_game_and_the_pairings(payoffs):
    games = pd.read_parquet(payoffs / "games.parquet")
    ax = game_heatmap(games, "g86")
    assert isinstance(ax, Axes)
    np.testing.assert_allclose(np.asarray(ax.collections[0].get_array()).reshape(8, 6), A)
    assert [t.get_text() for t in ax.get_yticklabels()] == [f"row_{i}" for i in range(8)]
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"col_{j}" for j in range(6)]
    plt.close(ax.figure)
    ax = game_heatmap(games, "gs", payoff="col_payoff")
    np.testing.assert_allclose(np.asarray(ax.collections[0].get_array()).reshape(4, 3), GENERAL[1])
    plt.close(ax.figure)
    summary = pd.read_parquet(payoffs / "summary.parquet")
    ax = pairing_heatmap(summary, "g86")
    table = payoff_table(summary, "g86")
    np.testing.assert_allclose(
        np.asarray(ax.collections[0].get_array()).reshape(4, 3), table.to_numpy()
    )
    assert [t.get_text() for t in ax.get_yticklabels()] == list(DRIVERS)
    plt.close(ax.figure)


#: Entrants with long names, as a tournament of parameterised learners has them.
LONG_NAMES = [
    "regret_matching_plus",
    "optimistic_hedge(eta=0.05)",
    "fictitious_play",
    "hedge(eta=0.1)",
    "best_response",
    "mypackage.learners:Cautious",
]


def test_the_pairing_heatmaps_column_names_never_touch():
    """Rotated 30 degrees, long entrants' names reached over each other on the pairings axis."""
    pairs = itertools.product(LONG_NAMES, LONG_NAMES)
    summary = pd.DataFrame(
        [("s", driver, nature, 0.5) for driver, nature in pairs],
        columns=["scenario", "driver", "nature", "value"],
    )
    ax = pairing_heatmap(summary)
    try:
        ax.figure.canvas.draw()
        boxes = [label.get_window_extent() for label in ax.get_xticklabels()]
        assert [label.get_text() for label in ax.get_xticklabels()] == LONG_NAMES
        assert all(label.get_rotation() == 90 for label in ax.get_xticklabels())
        for first, second in itertools.combinations(boxes, 2):
            assert not first.overlaps(second)
    finally:
        plt.close(ax.figure)
    short = summary.assign(nature=summary["nature"].map(lambda n: f"n{LONG_NAMES.index(n)}"))
    ax = pairing_heatmap(short)
    try:  # names that fit their cells stay level
        assert all(label.get_rotation() == 0 for label in ax.get_xticklabels())
    finally:
        plt.close(ax.figure)


def test_log_axes_are_labelled_in_plain_text():
    """With matplotlib's mathematics off in the reports (a "$" in a name is text), the log
    axes showed their labels as raw mathtext, "$\\mathdefault{10^{1}}$", running together."""
    log = synthetic_log(2)
    log = log.assign(driver_regret=np.where(log["driver"] == "learner_0", 0.0, -log["nash_conv"]))
    for grid in (regret_plot(synthetic_log(2)), regret_plot(log)):  # a log, a symmetric log axis
        try:
            with plt.rc_context({"text.parse_math": False}):
                grid.figure.canvas.draw()
            ax = grid.axes.flat[0]
            xs = [label.get_text() for label in ax.get_xticklabels()]
            ys = [label.get_text() for label in ax.get_yticklabels()]
            assert {"10⁰", "10¹", "10²"} <= set(xs)
            assert all("$" not in text and "mathdefault" not in text for text in xs + ys)
            assert any(text for text in ys)
        finally:
            plt.close(grid.figure)
    assert {"−10⁻¹", "0"} <= set(ys)  # the symmetric log axis keeps the signs


def test_the_leaderboard_plot_ranks_each_side(payoffs):
    board = pd.read_parquet(payoffs / "leaderboard.parquet")
    grid = leaderboard_plot(board, "gs")
    assert list(grid.axes_dict) == ["driver", "nature"]
    for role, ax in grid.axes_dict.items():
        rows = board[(board["scenario"] == "gs") & (board["role"] == role)].sort_values("rank")
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert labels == [
            f"{r}. {name}" for r, name in zip(rows["rank"], rows["learner"], strict=True)
        ]
        (points,) = [line for line in ax.get_lines() if line.get_marker() == "o"]
        np.testing.assert_allclose(points.get_xdata(), rows["score"])
    plt.close(grid.figure)


def test_the_strategy_plot_draws_the_average_and_the_equilibrium(selfplay):
    strategies = pd.read_parquet(selfplay / "strategies.parquet")
    equilibrium = solve_zero_sum(A)
    reference = {f"col_{j}": p for j, p in enumerate(equilibrium.col)}
    grid = strategy_plot(strategies, [0], "nature", equilibrium=reference)
    (ax,) = grid.axes.flat
    assert ax.get_title() == "hedge vs regret_matching, seed 0"
    # nature is a name, without an article ("The nature's" was a typo)
    assert (
        grid.figure.get_suptitle() == "Nature's average strategy over time; dashed: the equilibrium"
    )
    solid = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
    dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert len(solid) == len(dashed) == 6
    col_3 = strategies[(strategies["player"] == "nature") & (strategies["strategy"] == "col_3")]
    assert any(np.array_equal(line.get_ydata(), col_3["average"].to_numpy()) for line in solid)
    assert sorted(line.get_ydata()[0] for line in dashed) == sorted(equilibrium.col)
    plt.close(grid.figure)


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda r: regret_plot(r.log), ValueError, r"holds the scenarios g86, gs: choose one"),
        (
            lambda r: regret_plot(r.log, "nope"),
            ValueError,
            r"scenario 'nope' is not in the log table \(it has: g86, gs\)",
        ),
        (lambda r: side_curves(r.log, "loss", "g86"), ValueError, r"unknown metric 'loss'"),
        (
            lambda r: regret_plot(r.log.drop(columns="nature_regret"), "g86"),
            ValueError,
            r"lacks the column\(s\) 'nature_regret'",
        ),
        (
            lambda r: strategy_plot(r.strategies, [999], "driver"),
            ValueError,
            r"match\(es\) \[999\] are not in",
        ),
        (
            lambda r: strategy_plot(r.strategies, [0], "referee"),
            ValueError,
            r"player must be one of driver, nature",
        ),
        (
            lambda r: game_heatmap(r.log, "g86"),
            ValueError,
            r"the games table lacks the column\(s\)",
        ),
    ],
)
def test_bad_input_to_the_plots_is_refused(payoffs, call, error, message):
    with pytest.raises(error, match=message):
        call(load_tournament(payoffs))
    assert plt.get_fignums() == []


def test_the_notebook_example_of_the_docs_runs(road, tmp_path, monkeypatch):
    text = (ROOT / "docs" / "reports.md").read_text(encoding="utf-8")
    (example,) = re.findall(r"```python\n(.*?)```", text, re.S)
    assert 'load_tournament("runs/t8x6")' in example
    monkeypatch.chdir(tmp_path)
    exec(example.replace("runs/t8x6", str(road)), {})
    assert (tmp_path / "regret.pdf").read_bytes().startswith(b"%PDF")
    assert (tmp_path / "current.png").read_bytes().startswith(b"\x89PNG")
    assert plt.get_fignums() == []
