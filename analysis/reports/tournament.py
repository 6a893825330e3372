"""The report of a tournament or a self-play run: one self-contained HTML page, and Markdown.

``nature-game tournament --out DIR`` and ``nature-game selfplay --out DIR`` write a results
directory (:mod:`analysis.tournaments.store`); :func:`write_tournament_report` reads it back
checked (:func:`analysis.tournaments.store.load_tournament`), draws its figures
(:mod:`analysis.reports.learning_plots`) and writes ``DIR/report.html`` and ``DIR/report.md`` (with
``DIR/figures/``) through :func:`analysis.reports.document.write_document`.
:func:`analysis.reports.reproduce.write_report` calls it for every directory that holds a
tournament's
manifest.

The report of a **tournament**:

* *Run*: the entrants (fixed strategies marked), the scenarios, ``T``, the logging step, the
  seeds (repetitions), the master seed, the feedback and the number of matches;
* *Leaderboard*: per scenario and side, every entrant's rank, score (mean payoff) ± the
  half-width of its 95% Student t interval over seeds, final average regret and mean NashConv
  (``leaderboard.parquet``, :func:`analysis.tournaments.leaderboard.leaderboard`), and a figure of
  it;
* per *scenario*: the game's payoff heatmap; the equilibrium beside the learners' strategies
  (:func:`strategy_table`); the heatmap of the mean payoff of every pairing; the regret,
  exploitability and game-value curves; the average strategies over time in the matches of
  seed 0 of every driver learner against the first nature entrant and of every nature learner
  against the first driver entrant.

A **self-play** run is a tournament of one match: its report has the match's summary in
place of the leaderboard and no pairing heatmap; its curves and its strategies over time are
those of its one match.

The equilibrium of a zero-sum game is the exact one of linear programming
(:func:`analysis.equilibrium.solve_zero_sum`: von Neumann's maximin strategies); of a
general-sum game, the first equilibrium of vertex enumeration
(:func:`analysis.equilibrium.nash_equilibria`; Lemke-Howson for a game past vertex
enumeration's size guard, :data:`analysis.equilibrium.VERTEX_WORK_LIMIT`, or when enumeration
gives none), and the report says which. Every equilibrium shown is verified
(:func:`analysis.equilibrium.verify_equilibrium`); when no method gives one that passes, the
report shows none and says why.

A directory whose tournament is unfinished raises :class:`analysis.reports.document.ReportError`
("finish it with --resume"); a missing or corrupt file raises the store's
:class:`analysis.tournaments.store.ResultsDirectoryError`, naming the file.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.equilibrium import (
    VERTEX_WORK_LIMIT,
    DegenerateGameWarning,
    Equilibrium,
    EquilibriumError,
    nash_equilibria,
    solve_zero_sum,
    vertex_work,
)
from analysis.reports.document import (
    Block,
    Heading,
    Paragraph,
    ReportError,
    Table,
    draw_figure,
    format_floats,
    number,
    with_ci,
    write_document,
)
from analysis.reports.learning_plots import (
    SIDES,
    exploitability_plot,
    game_heatmap,
    leaderboard_plot,
    pairing_heatmap,
    possessive,
    regret_plot,
    strategy_plot,
    value_plot,
)
from analysis.tournaments.spec import GameSource, parse_entrant
from analysis.tournaments.store import MANIFEST, TournamentResult, games_frame, load_tournament
from nature_game.base.matrix_game import MatrixGame

__all__ = [
    "SolvedGame",
    "final_strategies",
    "leaderboard_table",
    "shown_matches",
    "solve_game",
    "strategy_table",
    "tournament_blocks",
    "write_tournament_report",
]

_FEEDBACK = {
    "expected": "expected: each learner is told its payoffs against the opponent's mixed strategy",
    "sampled": "sampled: each learner is told its payoffs against the opponent's drawn action",
}


# --- the equilibrium and the learners' strategies ---------------------------------------------


@dataclass(frozen=True)
class SolvedGame:
    """A game's equilibrium, as the report shows it.

    Attributes:
        equilibrium: the equilibrium (verified: :func:`analysis.equilibrium.verify_equilibrium`),
            or ``None`` when no method gave one that passes.
        method: how it was found, in words (``"LP"`` or the general-sum method).
        zero_sum: whether the game is zero-sum.
        count: how many equilibria the method found (1 for the LP).
        degenerate: whether the game looks degenerate (equilibria may be missing).
        refused: why no equilibrium is shown (the solver's refusal), when none is.
    """

    equilibrium: Equilibrium | None
    method: str
    zero_sum: bool
    count: int = 1
    degenerate: bool = False
    refused: str = ""

    def describe(self) -> str:
        """One sentence: which equilibrium the report shows, and how it was found."""
        if self.equilibrium is None:
            kind = "zero-sum" if self.zero_sum else "general-sum"
            return f"The game is {kind}; no equilibrium is shown: {self.refused}."
        if self.zero_sum:
            return (
                "The game is zero-sum: its equilibrium is exact, both players' maximin "
                "strategies by linear programming (`solve_zero_sum`, HiGHS)."
            )
        text = (
            f"The game is general-sum: the equilibrium shown is the first of {self.count} that "
            f"nashpy's {self.method} found (`nash_equilibria`)"
        )
        if self.degenerate:
            text += "; the game looks degenerate, so some may be missing"
        return text + "."


def solve_game(game: MatrixGame) -> SolvedGame:
    """The equilibrium the report shows for ``game`` (see the module docstring)."""
    if game.is_zero_sum:
        try:
            return SolvedGame(solve_zero_sum(game), "LP", zero_sum=True)
        except EquilibriumError as err:
            return SolvedGame(None, "LP", True, 0, refused=str(err))
    methods = {"vertex_enumeration": "vertex enumeration", "lemke_howson": "Lemke-Howson"}
    if vertex_work(*game.shape) > VERTEX_WORK_LIMIT:
        del methods["vertex_enumeration"]
    refused = ""
    for method, words in methods.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DegenerateGameWarning)
            try:
                found = nash_equilibria(game, method)
            except EquilibriumError as err:
                refused, found = str(err), []
        degenerate = any(issubclass(w.category, DegenerateGameWarning) for w in caught)
        for warning in caught:
            if not issubclass(warning.category, DegenerateGameWarning):
                warnings.warn_explicit(
                    warning.message, warning.category, warning.filename, warning.lineno
                )
        if found:
            return SolvedGame(found[0], words, False, len(found), degenerate)
    return SolvedGame(None, words, False, 0, degenerate, refused)


def _learners(entrants: Sequence[str]) -> list[str]:
    return [text for text in entrants if parse_entrant(text).is_learner]


def final_strategies(strategies: pd.DataFrame, scenario: str) -> pd.Series:
    """Each entrant's mean final average strategy over its matches on each side.

    The final average strategy of a match is its ``average`` at its last logged round (round
    ``T``); the mean is over the entrant's matches on that side in ``scenario`` (every opponent
    and seed).

    Returns:
        The means, indexed by (``player``, ``entrant``, ``strategy``).
    """
    rows = strategies[strategies["scenario"].astype(str) == str(scenario)]
    final = rows[rows["t"] == rows.groupby("match")["t"].transform("max")]
    player = final["player"].astype(str)
    entrant = np.where(player == "driver", final["driver"].astype(str), final["nature"].astype(str))
    frame = pd.DataFrame(
        {
            "player": player.to_numpy(),
            "entrant": entrant,
            "strategy": final["strategy"].astype(str).to_numpy(),
            "average": final["average"].to_numpy(dtype=float),
        }
    )
    return frame.groupby(["player", "entrant", "strategy"], sort=False)["average"].mean()


def strategy_table(result: TournamentResult, scenario: str, solved: SolvedGame) -> pd.DataFrame:
    """The equilibrium beside every learner entrant's mean final average strategy.

    Rows: each pure strategy of the driver (the game's row order), then of nature. Columns:
    ``player``, ``strategy``, ``equilibrium`` (the probability of ``solved``'s equilibrium),
    then one per learner entrant (drivers first, then the natures not yet listed): its mean
    final average strategy over its matches on that side (:func:`final_strategies`), NaN on
    a side it did not play. Fixed strategies are left out: they play their pure strategy.
    """
    game = result.games[scenario]
    tournament = result.tournament
    sides = {"driver": _learners(tournament.drivers), "nature": _learners(tournament.natures)}
    columns = list(dict.fromkeys([*sides["driver"], *sides["nature"]]))
    means = final_strategies(result.strategies, scenario)
    rows = []
    for side, names in zip(SIDES, (game.row_names, game.col_names), strict=True):
        eq = None if solved.equilibrium is None else getattr(solved.equilibrium, _EQ_SIDE[side])
        for index, name in enumerate(names):
            row = {
                "player": side,
                "strategy": name,
                # nashpy's vertices hold -0.0 and -1e-17: shown as 0
                "equilibrium": np.nan if eq is None else max(float(eq[index]), 0.0) + 0.0,
            }
            for learner in columns:
                row[learner] = (
                    float(means.get((side, learner, name), np.nan))
                    if learner in sides[side]
                    else np.nan
                )
            rows.append(row)
    return pd.DataFrame(rows, columns=["player", "strategy", "equilibrium", *columns])


_EQ_SIDE = {"driver": "row", "nature": "col"}


# --- reading ----------------------------------------------------------------------------------


def _check_finished(directory: Path) -> None:
    """Refuse an unfinished tournament clearly; anything unreadable is load_tournament's to say."""
    try:
        manifest = json.loads((directory / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return
    if not isinstance(manifest, dict) or manifest.get("complete") is not False:
        return
    if manifest.get("kind") == "self-play":
        how = "run it again (`nature-game selfplay` with the same options and --force)"
    else:
        how = "finish it with --resume (the same `nature-game tournament` command)"
    raise ReportError(
        f"{directory / MANIFEST}: the {manifest.get('kind', 'tournament')} in {directory} is "
        f"unfinished ({manifest.get('matches', '?')} matches planned): {how}, then write its "
        "report"
    )


# --- the blocks -------------------------------------------------------------------------------


def _slug(name: str, taken: set[str]) -> str:
    """A figure-name and anchor-safe form of a scenario's name, unique among ``taken``."""
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-._") or "scenario"
    unique, count = slug, 1
    while unique in taken:
        count += 1
        unique = f"{slug}-{count}"
    taken.add(unique)
    return unique


def _entrant_list(entrants: Sequence[str]) -> str:
    return ", ".join(
        text if parse_entrant(text).is_learner else f"{text} (fixed strategy)" for text in entrants
    )


def _scenario_words(scenario: GameSource, game: MatrixGame) -> str:
    m, n = game.shape
    shape = f"{m} × {n}, {'zero-sum' if game.is_zero_sum else 'general-sum'}"
    if scenario.kind == "payoffs":
        return f"{scenario.name}: the payoff file {scenario.source} ({shape})"
    primitives = f", the primitives of {scenario.primitives}" if scenario.primitives else ""
    if scenario.metagame == "exact":
        found = (
            f"road {scenario.source}'s exact meta-game (the MDP of nature_game.exact){primitives}, "
            f"episodes of {scenario.steps} steps ({shape})"
        )
    else:
        found = (
            f"road {scenario.source}'s meta-game{primitives}, estimated from {scenario.games} "
            f"games of {scenario.steps} steps per pair ({shape})"
        )
    if scenario.kind == "env":
        return (
            f"{scenario.name}: play in the environment of road {scenario.source}, every round's "
            f"payoffs its own episodes of {scenario.steps} steps; NashConv in the {found}"
        )
    return f"{scenario.name}: {found}"


def _game_caption(scenario: GameSource, game: MatrixGame) -> str:
    """How the heatmap's game was found: exact, estimated (its largest standard error), read."""
    if game.standard_errors is not None:
        largest = number(float(np.max(game.standard_errors)))
        return f"; estimated, the largest standard error {largest}."
    if scenario.metagame == "exact":
        return "; exact (the MDP of nature_game.exact), with no sampling error."
    return "."


def _run_blocks(result: TournamentResult) -> list[Block]:
    tournament = result.tournament
    matches = len(result.summary)
    rows = [
        ("kind", tournament.kind),
        ("driver entrants", _entrant_list(tournament.drivers)),
        ("nature entrants", _entrant_list(tournament.natures)),
        *(
            (f"scenario {index + 1}", _scenario_words(s, result.games[s.name]))
            for index, s in enumerate(tournament.scenarios)
        ),
        ("iterations (T)", str(tournament.iterations)),
        ("logged every", f"{tournament.log_every} rounds, and the last"),
        ("seeds (repetitions of every pairing)", str(tournament.seeds)),
        ("master seed", str(tournament.seed)),
        ("feedback", _FEEDBACK[tournament.payoffs]),
        (
            "matches",
            f"{matches} ({len(tournament.scenarios)} scenario(s) × {tournament.seeds} seed(s) × "
            f"{len(tournament.drivers)} driver(s) × {len(tournament.natures)} nature(s))",
        ),
        ("fingerprint", result.fingerprint[:16]),
    ]
    return [
        Heading(2, "Run", "run"),
        Table(
            pd.DataFrame(rows, columns=["setting", "value"]),
            f"What was played (`{MANIFEST}`); every match has its own seed, from the master "
            "seed's spawn tree.",
        ),
    ]


def leaderboard_table(board: pd.DataFrame) -> pd.DataFrame:
    """One scenario's and side's rows of the leaderboard, as the report shows them.

    With a column ``exploitability`` when the rows have one that is not all NaN (the driver
    entrants of a road scenario; :mod:`analysis.tournaments.exploitability`).
    """
    table = pd.DataFrame(
        {
            "rank": board["rank"].astype(str).to_numpy(),
            "learner": board["learner"].astype(str).to_numpy(),
            "score ± 95% CI": [
                with_ci(score, high - score)
                for score, high in zip(board["score"], board["ci_high"], strict=True)
            ],
            "regret": [number(value) for value in board["regret"]],
            "NashConv": [number(value) for value in board["nash_conv"]],
            "seeds": board["seeds"].astype(str).to_numpy(),
            "matches": board["matches"].astype(str).to_numpy(),
        }
    )
    if "exploitability" in board and board["exploitability"].notna().any():
        table["exploitability"] = [number(value) for value in board["exploitability"]]
    return table


def _leaderboard_blocks(result: TournamentResult, slugs: dict[str, str]) -> list[Block]:
    blocks: list[Block] = [
        Heading(2, "Leaderboard", "leaderboard"),
        Paragraph(
            "An entrant's score is its mean payoff: in each repetition (seed) the mean over all "
            "its opponents, then the mean over the repetitions, with the half-width of a 95% "
            "Student t confidence interval over the repetitions (none with one seed). Regret "
            "is its mean final average external regret, NashConv the mean NashConv of the "
            "final average strategies of its matches (`analysis.tournaments.leaderboard`). "
            "On a road, a driver entrant's exploitability is how much nature's exact best "
            "response (cars with probability at most the tournament's budget a step) takes "
            "from its normalised discounted value beyond the paper's mixture: a fixed "
            "strategy's own, a learner's that of the state-weighted mixture of its average "
            "strategy (`analysis.tournaments.exploitability`)."
        ),
    ]
    board = result.leaderboard
    for scenario in result.tournament.scenarios:
        name = scenario.name
        rows = board[board["scenario"].astype(str) == name]
        if len(result.tournament.scenarios) > 1:
            blocks.append(Heading(3, f"Scenario {name}", f"leaderboard-{slugs[name]}"))
        for role in SIDES:
            mine = rows[rows["role"].astype(str) == role].sort_values("rank")
            blocks.append(
                Table(
                    leaderboard_table(mine),
                    f"{name}: the {role} entrants, best first; the score is "
                    f"{possessive(role)} own mean payoff.",
                )
            )
        blocks.append(
            draw_figure(
                f"leaderboard_{slugs[name]}",
                f"{name}: every entrant's score with its 95% confidence interval over seeds, "
                "per side, rank 1 at the top.",
                lambda name=name: leaderboard_plot(board, name),
            )
        )
    return blocks


def _match_blocks(result: TournamentResult) -> list[Block]:
    match = result.summary.iloc[0]
    rows = [
        ("driver", str(match["driver"])),
        ("nature", str(match["nature"])),
        ("iterations", str(int(match["iterations"]))),
        ("the driver's mean payoff", number(match["value"])),
        ("nature's mean payoff", number(match["nature_value"])),
        ("the driver's final average regret", number(match["driver_regret"])),
        ("nature's final average regret", number(match["nature_regret"])),
        ("NashConv of the final average strategies", number(match["nash_conv"])),
        ("exploitability (NashConv / 2)", number(match["exploitability"])),
    ]
    return [
        Heading(2, "Match", "match"),
        Table(
            pd.DataFrame(rows, columns=["measure", "value"]),
            "The match at its end (`summary.parquet`); the mean payoffs are over all rounds.",
        ),
    ]


def shown_matches(result: TournamentResult, scenario: str, side: str) -> list[int]:
    """The matches whose ``side`` strategies the report draws over time.

    For a tournament, seed 0's matches of every learner entrant on ``side`` (in entrant
    order) against the first entrant of the other side; for a self-play run, its match.
    """
    summary = result.summary
    if result.tournament.kind == "self-play":
        return [int(summary["match"].iloc[0])]
    other = "nature" if side == "driver" else "driver"
    opponent = (result.tournament.natures if side == "driver" else result.tournament.drivers)[0]
    rows = summary[
        (summary["scenario"].astype(str) == scenario)
        & (summary["seed"] == 0)
        & (summary[other].astype(str) == opponent)
    ]
    learners = set(_learners(rows[side].astype(str).unique()))
    return [
        int(match)
        for match, entrant in zip(rows["match"], rows[side].astype(str), strict=True)
        if entrant in learners
    ]


def _strategy_blocks(
    result: TournamentResult, scenario: str, slug: str, solved: SolvedGame
) -> list[Block]:
    tournament = result.tournament
    blocks: list[Block] = [Heading(3, "Strategies over time", f"strategies-{slug}")]
    eq = solved.equilibrium
    game = result.games[scenario]
    for side, names, other, opponent in (
        ("driver", game.row_names, "nature", tournament.natures[0]),
        ("nature", game.col_names, "driver", tournament.drivers[0]),
    ):
        matches = shown_matches(result, scenario, side)
        if tournament.kind == "self-play":
            which = f"{possessive(side)} average strategy in the match"
        else:
            which = (
                f"every {side} learner's average strategy against the {other} entrant "
                f"{opponent} (seed 0)"
            )
        if not matches:
            blocks.append(Paragraph(f"No {side} entrant is a learner: nothing to draw."))
            continue
        reference = (
            None
            if eq is None
            else dict(zip(names, getattr(eq, _EQ_SIDE[side]).tolist(), strict=True))
        )
        blocks.append(
            draw_figure(
                f"strategies_{side}_{slug}",
                f"{scenario}: {which}, over the rounds (log scale), one line per pure strategy; "
                "dashed, the equilibrium's probabilities.",
                lambda matches=matches, side=side, reference=reference: strategy_plot(
                    result.strategies, matches, side, equilibrium=reference
                ),
            )
        )
    return blocks


def _verdict(result: TournamentResult, scenario: str, solved: SolvedGame) -> str:
    value = None if solved.equilibrium is None else solved.equilibrium.value
    text = solved.describe()
    if value is not None:
        text += f" Its value (the driver's payoff) is {number(value)}."
    if result.tournament.kind == "tournament":
        board = result.leaderboard[result.leaderboard["scenario"].astype(str) == scenario]
        best = {
            role: board[(board["role"] == role) & (board["rank"] == 1)].iloc[0] for role in SIDES
        }
        text += (
            f" The best driver entrant, {best['driver']['learner']}, scores "
            f"{number(best['driver']['score'])}; the best nature entrant, "
            f"{best['nature']['learner']}, scores {number(best['nature']['score'])}."
        )
    return text


def _scenario_blocks(
    result: TournamentResult, scenario: GameSource, slug: str, games: pd.DataFrame
) -> list[Block]:
    name = scenario.name
    game = result.games[name]
    solved = solve_game(game)
    tournament = result.tournament
    log = result.log
    blocks: list[Block] = [
        Heading(2, f"Scenario {name}", f"scenario-{slug}"),
        Paragraph(_scenario_words(scenario, game) + "."),
        Heading(3, "The game", f"game-{slug}"),
        draw_figure(
            f"game_{slug}",
            f"{name}: the driver's payoff of every pair of pure strategies (rows: the driver's, "
            "columns: nature's)" + _game_caption(scenario, game),
            lambda: game_heatmap(games, name),
        ),
        Heading(3, "Equilibrium and the learners' final strategies", f"equilibrium-{slug}"),
        Paragraph(_verdict(result, name, solved)),
        Table(
            format_floats(strategy_table(result, name, solved)),
            f"{name}: the equilibrium's probability of every pure strategy, the driver's then "
            "nature's, beside each learner entrant's final average strategy (round T), the mean "
            "over its matches on that side; — on a side it did not play. Fixed strategies are "
            "left out: they play their pure strategy.",
        ),
    ]
    if tournament.kind == "tournament":
        blocks += [
            Heading(3, "Pairings", f"pairings-{slug}"),
            draw_figure(
                f"pairings_{slug}",
                f"{name}: the driver's mean payoff of every (driver, nature) pairing, the mean "
                "over seeds: the tournament's empirical meta-game.",
                lambda: pairing_heatmap(result.summary, name),
            ),
        ]
    over = (
        "in the match"
        if tournament.kind == "self-play"
        else "the mean over the entrant's matches on that side (its opponents and seeds), with "
        "a 95% Student t band"
    )
    value = None if solved.equilibrium is None else solved.equilibrium.value
    blocks += [
        Heading(3, "Regret", f"regret-{slug}"),
        draw_figure(
            f"regret_{slug}",
            f"{name}: each side's average external regret over the rounds, {over}; one panel "
            "per entrant, both axes logarithmic (linear near zero when a curve reaches zero).",
            lambda: regret_plot(log, name),
        ),
        Heading(3, "Exploitability", f"exploitability-{slug}"),
        draw_figure(
            f"exploitability_{slug}",
            f"{name}: the exploitability (NashConv / 2) of the match's average strategies over "
            f"the rounds, {over}; 0 exactly at an equilibrium.",
            lambda: exploitability_plot(log, name),
        ),
        Heading(3, "Game value", f"value-{slug}"),
        draw_figure(
            f"value_{slug}",
            f"{name}: the driver's payoff in each round, x_t^T A y_t, {over}"
            + ("; dashed, the equilibrium value." if value is not None else "."),
            lambda: value_plot(log, name, equilibrium_value=value),
        ),
        *_strategy_blocks(result, name, slug, solved),
    ]
    return blocks


def tournament_blocks(result: TournamentResult, name: str) -> list[Block]:
    """The report of a tournament or self-play run, as blocks (see the module docstring).

    Args:
        result: the tables, as :func:`analysis.tournaments.store.load_tournament` reads them.
        name: what the report calls the results (the directory's name, say).
    """
    tournament = result.tournament
    games = games_frame(result.games)
    taken: set[str] = set()
    slugs = {s.name: _slug(s.name, taken) for s in tournament.scenarios}
    if tournament.kind == "self-play":
        title = "nature-game: self-play report"
        what = (
            f"The self-play run in `{name}`: one match, a repeated game of T rounds between "
            "the driver's learner (the row player) and nature's (the column player)"
        )
        middle = _match_blocks(result)
    else:
        title = "nature-game: tournament report"
        what = (
            f"The tournament in `{name}`: every driver entrant (the row player) against every "
            "nature entrant (the column player), each match a repeated game of T rounds"
        )
        middle = _leaderboard_blocks(result, slugs)
    blocks: list[Block] = [
        Heading(1, title),
        Paragraph(
            f"{what} (`analysis.tournaments.spec`, `analysis.selfplay`); after Rosman & "
            "Ramamoorthy (ICRA 2010), whose composition of primitives is a game against nature."
        ),
        *_run_blocks(result),
        *middle,
    ]
    for scenario in tournament.scenarios:
        blocks += _scenario_blocks(
            result, scenario, slugs[scenario.name], games[games["scenario"] == scenario.name]
        )
    return blocks


def write_tournament_report(results_dir: str | PathLike[str], *, name: str | None = None) -> Path:
    """Write ``report.html`` and ``report.md`` (with ``figures/``) for a tournament's directory.

    Args:
        results_dir: a finished tournament's or self-play run's results directory.
        name: what the report calls the results (default: the directory's name).

    Returns:
        The path of ``report.html``.

    Raises:
        ReportError: when the tournament is unfinished.
        ResultsDirectoryError: when a file is missing or cannot be read (naming it).
    """
    directory = Path(results_dir)
    _check_finished(directory)
    result = load_tournament(directory)
    return write_document(directory, tournament_blocks(result, name or directory.name))
