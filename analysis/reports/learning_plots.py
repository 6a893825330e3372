"""Figures of a tournament (or a self-play run), drawn from its tidy tables.

Each function takes one of the tables of a tournament's results directory (their schemas are
in :mod:`analysis.tournaments.store`: ``log.parquet``, ``strategies.parquet``,
``games.parquet``, ``summary.parquet``, ``leaderboard.parquet``) and returns the seaborn
``FacetGrid`` or the matplotlib ``Axes`` it drew on, in a new figure; like
:mod:`analysis.reports.plots`, it never shows, prints or closes anything (the caller closes
``grid.figure`` or ``ax.figure``). A table that holds several scenarios needs ``scenario``.

Learning curves, one panel per entrant (``col_wrap`` 4, so eight learners per side make two
rows), a line per side it played (driver blue, nature red), both axes shared:

* :func:`regret_plot`: each side's average external regret
  ``(max_i sum_s u_s(i) - sum_s u_s . p_s) / t`` (Cesa-Bianchi & Lugosi 2006, section 4.1)
  against ``t``; a no-regret learner's curve falls towards 0;
* :func:`exploitability_plot`: the exploitability (NashConv / 2, OpenSpiel's definition,
  Lanctot et al. 2019) of the match's average strategies against ``t``: 0 exactly at an
  equilibrium;
* :func:`value_plot`: the game value ``x_t^T A y_t`` (the driver's payoff) against ``t``,
  with the equilibrium value as a dashed line when given.

The line is the mean over the entrant's matches on that side (all its opponents and seeds,
:func:`side_curves`), the band a Student t confidence interval of that mean (none for a single
match). Time is on a log axis (the curves of no-regret learners fall like ``1 / sqrt(t)``);
regret and exploitability are on a log axis too, or a symmetric log axis (linear near zero)
when some curve reaches zero or below: a fixed strategy that is a best response has no regret
at all, and average regret can be negative.

* :func:`strategy_plot`: the average (or current) strategy of one player over ``t`` in chosen
  matches, one panel per match, the equilibrium's probabilities as dashed lines;
* :func:`game_heatmap`: a scenario's game, the driver's payoff of every pair of strategies;
* :func:`pairing_heatmap`: the tournament's empirical meta-game, the driver's mean payoff of
  every (driver, nature) pairing (:func:`analysis.tournaments.leaderboard.payoff_table`);
* :func:`leaderboard_plot`: every entrant's score (mean payoff) with its confidence interval
  over seeds, per side, in rank order (:func:`analysis.tournaments.leaderboard.leaderboard`).

Example:
    >>> from analysis.tournaments.store import load_tournament  # doctest: +SKIP
    >>> result = load_tournament("results")  # doctest: +SKIP
    >>> grid = regret_plot(result.log)  # doctest: +SKIP
    >>> grid.set(ylim=(1e-3, 1)); grid.figure.savefig("regret.pdf")  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib import ticker
from matplotlib.axes import Axes
from matplotlib.axis import Axis

from analysis.reports.plots import _half_widths, _require, grid_legend
from analysis.tournaments.leaderboard import payoff_table

__all__ = [
    "CURVE_METRICS",
    "SIDES",
    "SIDE_COLOURS",
    "exploitability_plot",
    "game_heatmap",
    "leaderboard_plot",
    "pairing_heatmap",
    "possessive",
    "regret_plot",
    "side_curves",
    "strategy_plot",
    "value_plot",
]

#: The two sides of every match: the driver (rows) and nature (columns).
SIDES = ("driver", "nature")
#: Each side's colour, the same in every figure.
SIDE_COLOURS = {"driver": "#1f77b4", "nature": "#d62728"}
#: The metrics :func:`side_curves` averages, and how their axes are labelled; ``regret`` is
#: each side's own (``driver_regret`` or ``nature_regret``), the others the match's.
CURVE_METRICS = {
    "regret": "average external regret",
    "exploitability": "exploitability (NashConv / 2)",
    "nash_conv": "NashConv",
    "value": "game value",
}
#: Panels per row of a faceted figure.
COL_WRAP = 4
#: Heatmaps write their numbers into the cells up to this many cells.
_ANNOTATE_CELLS = 150
#: A curve below this fraction of the largest value counts as (near) zero for the axis.
_LOG_RANGE = 1e-3
_STYLE = "whitegrid"


# --- helpers ----------------------------------------------------------------------------------


def _one_scenario(frame: pd.DataFrame, scenario: str | None, what: str) -> pd.DataFrame:
    """The rows of ``scenario``; with ``None``, the only scenario of the table."""
    names = list(pd.unique(frame["scenario"].astype(str)))
    if scenario is None:
        if len(names) != 1:
            raise ValueError(f"{what} holds the scenarios {', '.join(names)}: choose one")
        return frame
    rows = frame[frame["scenario"].astype(str) == str(scenario)]
    if rows.empty:
        raise ValueError(f"scenario {scenario!r} is not in {what} (it has: {', '.join(names)})")
    return rows


def _title_name(rows: pd.DataFrame) -> str:
    return str(rows["scenario"].iloc[0])


def possessive(side: str) -> str:
    """A side's possessive as the reports write it: "the driver's", but "nature's".

    Nature is the opponent's name, so it takes no article ("nature's average strategy").

    Example:
        >>> possessive("driver"), possessive("nature").capitalize()
        ("the driver's", "Nature's")
    """
    return "nature's" if side == "nature" else f"the {side}'s"


#: Exponents written as superscripts, for :class:`_PlainLogFormatter`.
_SUPERSCRIPTS = str.maketrans("-0123456789", "\N{SUPERSCRIPT MINUS}⁰¹²³⁴⁵⁶⁷⁸⁹")


class _PlainLogFormatter(ticker.LogFormatter):
    r"""A log axis's tick labels as plain text (``10²``, ``−10⁻³``, ``2×10¹``), not mathtext.

    The reports draw with ``text.parse_math`` off, so that a ``$`` in a name is text
    (:func:`analysis.reports.document.draw_figure`); matplotlib's own log labels are
    mathtext (``$\mathdefault{10^{2}}$``) and would show as written, running into each
    other. Which ticks are labelled is :class:`matplotlib.ticker.LogFormatter`'s choice; on a
    symmetric log axis a negative tick keeps its sign.
    """

    def __call__(self, x: float, pos: int | None = None) -> str:
        if x == 0:
            return "0"
        if not super().__call__(x, pos):
            return ""
        exponent = math.floor(math.log10(abs(x)) + 1e-9)
        coefficient = round(abs(x) / 10.0**exponent, 6)
        power = "10" + str(exponent).translate(_SUPERSCRIPTS)
        sign = "\N{MINUS SIGN}" if x < 0 else ""
        return sign + (power if coefficient == 1 else f"{coefficient:g}×{power}")


def _plain_log_ticks(axis: Axis) -> None:
    """Plain-text labels (:class:`_PlainLogFormatter`) on a log or symmetric log axis."""
    axis.set_major_formatter(_PlainLogFormatter())
    if isinstance(axis.get_minor_formatter(), ticker.LogFormatter):
        axis.set_minor_formatter(_PlainLogFormatter())


def side_curves(
    log: pd.DataFrame, metric: str, scenario: str | None = None, level: float = 0.95
) -> pd.DataFrame:
    """Each entrant's mean curve of ``metric`` on each side, with its confidence interval.

    For side ``s`` and entrant ``e``, the matches are those where ``e`` played side ``s``
    (all its opponents and seeds); at every logged round ``t`` the mean over them of
    ``metric`` (for ``"regret"``, side ``s``'s own regret) and the half-width of its Student
    t confidence interval (NaN for a single match).

    Args:
        log: the log table: ``scenario``, ``driver``, ``nature``, ``t`` and the metric's
            column(s).
        metric: one of :data:`CURVE_METRICS`.
        scenario: the scenario (needed when the log holds several).
        level: the confidence level.

    Returns:
        One row per (side, learner, t): ``side``, ``learner``, ``t``, ``mean``,
        ``half_width``, ``low``, ``high``, ``matches``; sides in :data:`SIDES` order, learners
        in the order they first appear.

    Raises:
        ValueError: for an unknown metric, a missing column, an empty table or scenario.
    """
    if metric not in CURVE_METRICS:
        raise ValueError(f"unknown metric {metric!r}; expected one of {', '.join(CURVE_METRICS)}")
    columns = {side: f"{side}_regret" if metric == "regret" else metric for side in SIDES}
    _require(log, ("scenario", *SIDES, "t", *set(columns.values())), "the log table")
    rows = _one_scenario(log, scenario, "the log table")
    long = pd.concat(
        [
            pd.DataFrame(
                {
                    "side": side,
                    "learner": rows[side].astype(str).to_numpy(),
                    "t": rows["t"].to_numpy(),
                    "value": rows[columns[side]].to_numpy(dtype=float),
                }
            )
            for side in SIDES
        ],
        ignore_index=True,
    )
    stats = (
        long.groupby(["side", "learner", "t"], sort=False)["value"]
        .agg(["mean", "std", "count"])
        .reset_index()
    )
    half = _half_widths(stats["std"].to_numpy(), stats["count"].to_numpy(), level)
    curves = stats.assign(
        half_width=half,
        low=stats["mean"] - half,
        high=stats["mean"] + half,
        matches=stats["count"].astype(np.int64),
    )
    curves = curves.sort_values(["side", "t"], kind="stable").reset_index(drop=True)
    return curves[["side", "learner", "t", "mean", "half_width", "low", "high", "matches"]]


def _band(data: pd.DataFrame, *, color=None, label=None, **_) -> None:
    """One curve and its band, on the current axes (a FacetGrid's mapped function)."""
    ax = plt.gca()
    data = data.sort_values("t")
    ax.plot(data["t"], data["mean"], color=color, label=label, linewidth=1.4)
    band = data["half_width"].notna()
    if band.any():
        ax.fill_between(
            data["t"][band],
            data["low"][band],
            data["high"][band],
            color=color,
            alpha=0.2,
            linewidth=0,
        )


def _value_axis(grid: sns.FacetGrid, curves: pd.DataFrame) -> str:
    """A log axis for positive curves, a symmetric log one when some reach zero or below.

    The limits hold every curve, and its band up to the top; a band reaching lower than a
    third of the lowest curve (on a log axis) is cut.
    """
    means = curves["mean"]
    values = np.abs(means.to_numpy(dtype=float))
    values = values[np.isfinite(values) & (values > 0)]
    if values.size == 0:
        return "linear"
    floor = values.max() * _LOG_RANGE
    lowest = float(means.min())
    highest = float(np.nanmax(np.append(curves["high"].to_numpy(dtype=float), means.max())))
    if lowest > 0 and lowest >= floor:
        grid.set(yscale="log", ylim=(lowest / 3, highest * 1.6))
        scale = "log"
    else:
        threshold = 10.0 ** math.floor(math.log10(values[values >= floor].min()))
        for ax in grid.axes.flat:
            ax.set_yscale("symlog", linthresh=threshold)
        bottom = -threshold if lowest >= -threshold else 1.5 * lowest
        grid.set(ylim=(bottom, highest * 1.6 if highest > threshold else threshold))
        scale = "symlog"
    for ax in grid.axes.flat:
        _plain_log_ticks(ax.yaxis)
    return scale


def _time_grid(
    data: pd.DataFrame,
    panels: tuple[str, Sequence[str]],
    lines: tuple[str, Sequence[str], Mapping[str, object]],
    draw,
    labels: tuple[str, str, str],
    **draw_options,
) -> sns.FacetGrid:
    """Curves over ``t`` (a log axis) in panels four to a row.

    ``panels`` is (column, order), ``lines`` (column, order, palette) in each panel, ``draw``
    is mapped over them, and ``labels`` are the y axis's, the legend's and the figure's titles.
    """
    (col, col_order), (hue, hue_order, palette) = panels, lines
    with sns.axes_style(_STYLE):
        grid = sns.FacetGrid(
            data,
            col=col,
            col_order=col_order,
            col_wrap=min(COL_WRAP, len(col_order)),
            hue=hue,
            hue_order=hue_order,
            palette=palette,
            height=2.5,
            aspect=1.35,
            despine=False,
        )
        grid.map_dataframe(draw, **draw_options)
    ylabel, legend, title = labels
    grid.set(xscale="log")
    for ax in grid.axes.flat:
        _plain_log_ticks(ax.xaxis)
    grid.set_titles("{col_name}", size=9)
    grid.set_axis_labels("t (log scale)", ylabel)
    grid_legend(grid, legend, [str(level) for level in hue_order])
    grid.figure.suptitle(title, y=1.02)
    return grid


def _curve_grid(
    log: pd.DataFrame, metric: str, scenario: str | None, level: float, what: str
) -> sns.FacetGrid:
    curves = side_curves(log, metric, scenario, level)
    name = _title_name(_one_scenario(log, scenario, "the log table"))
    sides = [side for side in SIDES if side in set(curves["side"])]
    grid = _time_grid(
        curves,
        ("learner", list(pd.unique(curves["learner"]))),
        ("side", sides, SIDE_COLOURS),
        _band,
        (
            CURVE_METRICS[metric],
            "side",
            f"{name}: {what} (mean over the entrant's matches, {level:.0%} CI)",
        ),
    )
    if metric != "value":
        _value_axis(grid, curves)
    return grid


# --- learning curves --------------------------------------------------------------------------


def regret_plot(
    log: pd.DataFrame, scenario: str | None = None, *, level: float = 0.95
) -> sns.FacetGrid:
    """Average external regret against ``t``, per entrant and side (see the module docstring).

    Args:
        log: the log table (``log.parquet``); ``scenario`` is needed when it holds several.
        scenario: the scenario to draw.
        level: the confidence level of the bands.

    Returns:
        The ``FacetGrid``: one panel per entrant (``grid.axes_dict``), one line per side.
    """
    return _curve_grid(log, "regret", scenario, level, "average external regret per entrant")


def exploitability_plot(
    log: pd.DataFrame, scenario: str | None = None, *, level: float = 0.95
) -> sns.FacetGrid:
    """Exploitability (NashConv / 2) of the match's average strategies against ``t``.

    The same panels and lines as :func:`regret_plot`: a line is the mean exploitability of the
    matches the entrant played on that side.
    """
    return _curve_grid(
        log, "exploitability", scenario, level, "exploitability of the average strategies"
    )


def value_plot(
    log: pd.DataFrame,
    scenario: str | None = None,
    *,
    equilibrium_value: float | None = None,
    level: float = 0.95,
) -> sns.FacetGrid:
    """The game value ``x_t^T A y_t`` (the driver's payoff) against ``t``, per entrant and side.

    The panels and lines of :func:`regret_plot`, on a linear value axis, and
    ``equilibrium_value``, when given, as a dashed black line in every panel: a driver above
    it gains on its opponents; in a zero-sum game a nature entrant below it does.
    """
    grid = _curve_grid(log, "value", scenario, level, "the driver's payoff per round")
    if equilibrium_value is not None:
        for ax in grid.axes.flat:
            ax.axhline(equilibrium_value, color="black", linestyle="--", linewidth=1.0)
    return grid


# --- strategies -------------------------------------------------------------------------------


def strategy_plot(
    strategies: pd.DataFrame,
    matches: Sequence[int],
    player: str,
    *,
    which: str = "average",
    equilibrium: Mapping[str, float] | None = None,
) -> sns.FacetGrid:
    """One player's strategy over ``t`` in the chosen matches: a line per pure strategy.

    Args:
        strategies: the strategies table (``strategies.parquet``): ``match``, ``seed``,
            ``driver``, ``nature``, ``t``, ``player``, ``strategy`` and ``which``.
        matches: the matches, one panel each, in this order (titled "driver vs nature, seed").
        player: ``"driver"`` or ``"nature"``.
        which: ``"average"`` (the average strategy) or ``"current"`` (the one played).
        equilibrium: strategy -> probability, drawn as dashed lines in the strategies' colours.

    Returns:
        The ``FacetGrid``: one panel per match (``grid.axes_dict`` by its title), one line per
        strategy of ``player``.

    Raises:
        ValueError: for an unknown player or ``which``, a missing column or a match that is
            not in the table.
    """
    if player not in SIDES:
        raise ValueError(f"player must be one of {', '.join(SIDES)}, not {player!r}")
    if which not in ("average", "current"):
        raise ValueError(f"which must be 'average' or 'current', not {which!r}")
    _require(
        strategies,
        ("match", "seed", *SIDES, "t", "player", "strategy", which),
        "the strategies table",
    )
    matches = [int(match) for match in matches]
    if not matches:
        raise ValueError("strategy_plot needs at least one match")
    rows = strategies[
        strategies["match"].isin(matches) & (strategies["player"].astype(str) == player)
    ]
    missing = sorted(set(matches) - set(rows["match"]))
    if missing:
        raise ValueError(f"match(es) {missing} are not in the strategies table")
    labels = {
        int(match): f"{driver} vs {nature}, seed {seed}"
        for match, driver, nature, seed in rows[["match", "driver", "nature", "seed"]]
        .drop_duplicates("match")
        .itertuples(index=False)
    }
    order = [labels[match] for match in dict.fromkeys(matches)]
    data = pd.DataFrame(
        {
            "panel": rows["match"].map(labels).to_numpy(),
            "strategy": rows["strategy"].astype(str).to_numpy(),
            "t": rows["t"].to_numpy(),
            "probability": rows[which].to_numpy(dtype=float),
        }
    )
    names = list(pd.unique(data["strategy"]))
    palette = dict(
        zip(
            names,
            sns.color_palette("tab10" if len(names) <= 10 else "husl", len(names)),
            strict=True,
        )
    )
    dashed = "; dashed: the equilibrium" if equilibrium is not None else ""
    grid = _time_grid(
        data,
        ("panel", order),
        ("strategy", names, palette),
        sns.lineplot,
        (
            f"{which} probability",
            f"{player} strategy",
            f"{possessive(player).capitalize()} {which} strategy over time{dashed}",
        ),
        x="t",
        y="probability",
        linewidth=1.3,
    )
    if equilibrium is not None:
        for ax in grid.axes.flat:
            for name, probability in equilibrium.items():
                if name in palette:
                    ax.axhline(probability, color=palette[name], linestyle="--", linewidth=0.9)
    grid.set(ylim=(-0.02, 1.02))
    return grid


# --- heatmaps and the leaderboard ---------------------------------------------------------------


def _heatmap(table: pd.DataFrame, title: str, xlabel: str, ylabel: str, label: str) -> Axes:
    m, n = table.shape
    annotate = m * n <= _ANNOTATE_CELLS
    # room for column names stood upright (_fit_column_labels): about 0.085 in a character,
    # of which the figure's height holds 1.5 in already (an entrant's label can be long)
    upright = max(0.0, 0.085 * max((len(str(c)) for c in table.columns), default=0) - 1.5)
    with sns.axes_style("white"):
        fig, ax = plt.subplots(
            figsize=(min(14.0, 2.5 + 0.95 * n), min(12.0, 1.6 + 0.5 * m) + upright),
            layout="constrained",
        )
        sns.heatmap(
            table,
            ax=ax,
            cmap="viridis",
            annot=annotate,
            fmt=".3f",
            annot_kws={"size": 8},
            linewidths=0.5,
            cbar_kws={"label": label},
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.tick_params(axis="y", labelrotation=0)
    _fit_column_labels(ax, n)
    return ax


def _fit_column_labels(ax: Axes, columns: int) -> None:
    """The column names level where each fits its cell, else upright, so that none touch.

    A name rotated part way (30 or 45 degrees) still reaches over its neighbours' cells
    when it is long; upright, a label is one line high, far less than a cell's width. The
    figure is laid out first (a draw), so that the cells are measured at their final size.
    """
    figure = ax.figure
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    labels = ax.get_xticklabels()
    for label in labels:  # measured level (seaborn may have turned them already)
        label.set_rotation(0)
        label.set_horizontalalignment("center")
    cell = ax.get_window_extent(renderer).width / max(columns, 1)
    widest = max((label.get_window_extent(renderer).width for label in labels), default=0.0)
    ax.tick_params(axis="x", labelrotation=0 if widest <= 0.9 * cell else 90)


def game_heatmap(
    games: pd.DataFrame, scenario: str | None = None, *, payoff: str = "row_payoff"
) -> Axes:
    """A scenario's game: the payoff of every (driver strategy, nature strategy) pair.

    Args:
        games: the games table (``games.parquet``): ``scenario``, ``row_index``,
            ``col_index``, ``row``, ``col`` and ``payoff``.
        scenario: the scenario (needed when the table holds several).
        payoff: ``"row_payoff"`` (the driver's, the default) or ``"col_payoff"`` (nature's).

    Returns:
        The ``Axes``: rows the driver's strategies, columns nature's, in the game's order.
    """
    if payoff not in ("row_payoff", "col_payoff"):
        raise ValueError(f"payoff must be 'row_payoff' or 'col_payoff', not {payoff!r}")
    _require(games, ("scenario", "row_index", "col_index", "row", "col", payoff), "the games table")
    rows = _one_scenario(games, scenario, "the games table")
    table = rows.pivot(index="row_index", columns="col_index", values=payoff).sort_index(axis=0)
    table = table.sort_index(axis=1)
    table.index = rows.drop_duplicates("row_index").set_index("row_index")["row"].loc[table.index]
    table.columns = (
        rows.drop_duplicates("col_index").set_index("col_index")["col"].loc[table.columns]
    )
    whose = possessive("driver" if payoff == "row_payoff" else "nature")
    m, n = table.shape
    return _heatmap(
        table,
        f"{_title_name(rows)}: {whose} payoff ({m} × {n} game)",
        "nature's strategy",
        "driver's strategy",
        f"{whose.removeprefix('the ')} payoff",
    )


def pairing_heatmap(
    summary: pd.DataFrame, scenario: str | None = None, *, payoff: str = "value"
) -> Axes:
    """The tournament's empirical meta-game: the mean payoff of every (driver, nature) pairing.

    Args:
        summary: the summary table (``summary.parquet``).
        scenario: the scenario (needed when the table holds several).
        payoff: ``"value"`` (the driver's mean payoff, the default) or ``"nature_value"``.

    Returns:
        The ``Axes``: rows the driver entrants, columns the nature entrants, in their order;
        each cell the mean over seeds (:func:`analysis.tournaments.leaderboard.payoff_table`).
    """
    _require(summary, ("scenario", *SIDES, payoff), "the summary table")
    rows = _one_scenario(summary, scenario, "the summary table")
    table = payoff_table(rows, _title_name(rows), payoff)
    whose = possessive("driver" if payoff == "value" else "nature")
    return _heatmap(
        table,
        f"{_title_name(rows)}: {whose} mean payoff per pairing (mean over seeds)",
        "nature entrant",
        "driver entrant",
        f"{whose.removeprefix('the ')} mean payoff",
    )


def _scores(data: pd.DataFrame, *, color=None, **_) -> None:
    ax = plt.gca()
    data = data.sort_values("rank")
    positions = np.arange(len(data))
    lower = (data["score"] - data["ci_low"]).fillna(0.0).to_numpy()
    upper = (data["ci_high"] - data["score"]).fillna(0.0).to_numpy()
    ax.errorbar(
        data["score"].to_numpy(),
        positions,
        xerr=np.vstack([lower, upper]),
        fmt="o",
        color=color,
        capsize=3,
        markersize=5,
    )
    ax.set_yticks(
        positions,
        [f"{rank}. {name}" for rank, name in zip(data["rank"], data["learner"], strict=True)],
    )
    ax.set_ylim(len(data) - 0.5, -0.5)  # rank 1 at the top


def leaderboard_plot(board: pd.DataFrame, scenario: str | None = None) -> sns.FacetGrid:
    """Every entrant's score with its confidence interval over seeds, per side, by rank.

    Args:
        board: the leaderboard (``leaderboard.parquet``): ``scenario``, ``role``, ``rank``,
            ``learner``, ``score``, ``ci_low``, ``ci_high``.
        scenario: the scenario (needed when the table holds several).

    Returns:
        The ``FacetGrid``: one panel per side (``grid.axes_dict["driver"]``), each with its own
        axes (the sides' payoffs differ), rank 1 at the top.
    """
    _require(
        board,
        ("scenario", "role", "rank", "learner", "score", "ci_low", "ci_high"),
        "the leaderboard",
    )
    rows = _one_scenario(board, scenario, "the leaderboard")
    roles = [role for role in SIDES if role in set(rows["role"])]
    tallest = int(rows.groupby("role").size().max())
    with sns.axes_style(_STYLE):
        grid = sns.FacetGrid(
            rows,
            col="role",
            col_order=roles,
            hue="role",
            hue_order=roles,
            palette=SIDE_COLOURS,
            sharex=False,
            sharey=False,
            height=max(2.2, 0.35 * tallest + 1.0),
            aspect=1.4,
            despine=False,
        )
        grid.map_dataframe(_scores)
    grid.set_titles("{col_name}s")
    grid.set_axis_labels("score (mean payoff, 95% CI over seeds)", "")
    grid.figure.suptitle(f"{_title_name(rows)}: leaderboard", y=1.03)
    return grid
