"""Figures after Rosman & Ramamoorthy (ICRA 2010), drawn from the tidy tables of a run.

Each function takes the tidy frame(s) that ``nature-game reproduce`` writes (their schemas are
in :mod:`analysis.reports.reproduce`) and returns the seaborn ``FacetGrid``, the matplotlib
``Axes`` or (for a figure of several panels that are not facets) the matplotlib ``Figure`` it
drew on, in a new figure; it never shows, prints or closes anything. The caller owns the figure
and closes it (``plt.close(ax.figure)``, ``plt.close(grid.figure)`` or ``plt.close(figure)``).

* :func:`lane_use_plot` follows the paper's figure 3(c): lane use of expert and apprentice on
  each basis road, with their collisions per step;
* :func:`game_value_plot` follows figures 4(b) and 5(b): the composite's game value per region
  over the iterations of the game against nature, as a running mean (:func:`running_window`
  iterations) with its 95% confidence band;
* :func:`weights_plot` follows figures 4(d) and 5(d): the weights the composite plays in each
  region (``composites.parquet``: ``w(T+1)`` against a fixed nature, the time average when
  nature learns);
* :func:`assessment_plot` follows figures 7 (deviations from the paved road per step) and 8
  (collisions per step) on the assessment roads sorted by length, one panel per primitive,
  each beside the composite(s) and the primitive average;
* :func:`mwal_plot` shows MWAL's game value over its iterations, one line per primitive, on the
  game's whole scale and zoomed, with the spread of the last iterations
  (:func:`mwal_spread`).

The assessment table names the run's composite ``composite``; a composite of the other mode
assessed beside it is ``composite (MODE)`` (:func:`is_composite`). Given the run's ``mode``,
the figures and :func:`assessment_summary` label the first ``composite (MODE)`` too
(:func:`composite_label`), so that every composite is named by its mode.

matplotlib's ``Agg`` backend is selected when this module is imported, so that everything works
without a display.

:func:`confidence_interval` (Student t, :mod:`analysis.stats`) gives the error bars of
:func:`assessment_plot` and the confidence intervals of the report's tables.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from analysis.stats import confidence_interval, t_quantile
from nature_game.base.checks import positive_integer
from nature_game.base.errors import ParameterError

__all__ = [
    "COMPOSITE",
    "METRICS",
    "MWAL_REFERENCE",
    "PRIMITIVE_AVERAGE",
    "MWALSpread",
    "assessment_plot",
    "assessment_summary",
    "composite_label",
    "composite_mode",
    "confidence_interval",
    "game_value_plot",
    "game_value_window",
    "grid_legend",
    "is_composite",
    "lane_use_plot",
    "mwal_plot",
    "mwal_spread",
    "natural_key",
    "nature_weights_plot",
    "running_window",
    "series_order",
    "t_quantile",
    "weights_plot",
]

#: The run's composite policy in the assessment table; a composite of another mode assessed
#: beside it is named ``"composite (MODE)"``.
COMPOSITE = "composite"
#: The name of the series that averages the primitives in :func:`assessment_plot`.
PRIMITIVE_AVERAGE = "primitive average"
#: The assessment metrics and how their axes are labelled.
METRICS: dict[str, str] = {
    "deviations_per_step": "deviations from the paved road per step",
    "collisions_per_step": "collisions per step",
}
#: MWAL's game value where the apprentice's feature expectations equal the expert's: there
#: ``G(i, mu) = ((1 - gamma)(mu(i) - mu_E(i)) + 2) / 4`` is 1/2 for every feature ``i``
#: (:mod:`nature_game.learning.mwal`), so ``w . G`` is 1/2 whatever the weights.
MWAL_REFERENCE = 0.5
#: The paper's "broad" and "narrow" basis roads (docs/game.md).
_BROAD = frozenset({"R1", "R2", "R4", "R5"})
_NARROW = frozenset({"R3", "R6", "R7", "R8"})
#: The drivers of the primitives table, in the order they are drawn.
_DRIVERS = ("expert", "apprentice")
#: The running mean of :func:`game_value_plot` spans this fraction of the iterations.
_RUNNING_SHARE = 20
#: The band of :func:`mwal_plot`'s zoomed panel: the reference plus or minus this many spreads.
_MWAL_BAND = 2.0
_STYLE = "whitegrid"


# --- helpers ----------------------------------------------------------------------------------


def natural_key(name: object) -> tuple[object, ...]:
    """A sort key that puts ``"R2"`` before ``"R10"`` and ``"fig4"`` before ``"fig5"``.

    Args:
        name: a name (converted with ``str``).

    Returns:
        The name split into text and integer parts, for ``sorted(..., key=natural_key)``.

    Example:
        >>> sorted(["R10", "fig5", "R2", "fig4"], key=natural_key)
        ['R2', 'R10', 'fig4', 'fig5']
    """
    parts = re.split(r"(\d+)", str(name))
    return tuple(int(part) if index % 2 else part for index, part in enumerate(parts))


def _natural_order(values: Iterable[object]) -> list[str]:
    return sorted({str(value) for value in values}, key=natural_key)


def _require(frame: pd.DataFrame, columns: Sequence[str], what: str) -> None:
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"{what} must be a pandas DataFrame, not {type(frame).__name__}")
    missing = [column for column in columns if column not in frame.columns]
    if missing:
        raise ValueError(
            f"{what} lacks the column(s) {', '.join(map(repr, missing))}; "
            f"it has {', '.join(map(repr, frame.columns))}"
        )
    if frame.empty:
        raise ValueError(f"{what} has no rows")


def _half_widths(std: np.ndarray, count: np.ndarray, level: float) -> np.ndarray:
    """Student t half-widths ``t_{(1+level)/2, n-1} s / sqrt(n)``; NaN where ``n == 1``.

    The same interval as :func:`analysis.stats.confidence_interval`, for many groups at once.
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"the confidence level must lie in (0, 1), not {level!r}")
    count = np.asarray(count, dtype=np.int64)
    quantiles = {n: t_quantile((1.0 + level) / 2.0, n - 1) for n in np.unique(count) if n > 1}
    q = np.array([quantiles.get(n, math.nan) for n in count], dtype=float)
    return q * std / np.sqrt(count)


#: The columns of the composition table (Algorithm 2's log) and of the composites' table.
_COMPOSITION_COLUMNS = ("road", "region", "iteration", "primitive", "weight", "game_value")
_COMPOSITES_COLUMNS = ("road", "region", "primitive", "weight")
_NATURE_COLUMNS = ("road", "region", "iteration", "strategy", "weight")


def _one_road(
    table: pd.DataFrame,
    road: str,
    columns: Sequence[str] = _COMPOSITION_COLUMNS,
    what: str = "the composition table",
) -> pd.DataFrame:
    """The rows of ``road`` in ``table`` (``what``, with ``columns``); a missing road refused."""
    _require(table, columns, what)
    rows = table[table["road"].astype(str) == str(road)]
    if rows.empty:
        roads = ", ".join(_natural_order(table["road"]))
        raise ValueError(f"road {road!r} is not in {what} (it has: {roads})")
    return rows


def _primitive_colours(primitives: Sequence[str]) -> dict[str, tuple[float, float, float]]:
    """One colour per primitive, the same in every figure; grey and black are kept for others."""
    tab10 = sns.color_palette("tab10", 10)
    colours = [colour for index, colour in enumerate(tab10) if index != 7]  # 7 is grey
    if len(primitives) > len(colours):
        colours = sns.color_palette("husl", len(primitives))
    return {name: colours[index] for index, name in enumerate(primitives)}


def _region_labels(regions: pd.Series) -> tuple[pd.Series, list[str]]:
    labels = regions.astype(int).astype(str)
    return labels, _natural_order(labels)


def _legend_outside(ax: Axes, title: str, **options: object) -> None:
    """The legend to the right of the axes, off the data."""
    ax.legend(title=title, loc="upper left", bbox_to_anchor=(1.01, 1.0), **options)


def grid_legend(
    grid: sns.FacetGrid,
    title: str,
    order: Sequence[str] | None = None,
    *,
    colours: Mapping[str, object] | None = None,
) -> None:
    """A faceted figure's legend to the right of its panels, as ``FacetGrid.add_legend`` puts it.

    ``add_legend`` makes room for the legend by drawing the whole figure twice and laying it
    out again (about a third of a faceted figure's time in a report); the reports crop each
    PNG to what was drawn (:func:`analysis.reports.document.draw_figure`), so a legend placed
    just right of the panels is kept without that. Its entries are the grid's hue levels
    (in ``order`` when given) with the artists the grid drew them with; ``grid.legend`` is the
    legend, as after ``add_legend``. ``colours`` (level -> colour) gives bars' entries
    instead, a patch each: seaborn records no artist for the bars of a ``catplot``
    drawn without its own legend.
    """
    if colours is not None:
        drawn = {label: Patch(facecolor=colour) for label, colour in colours.items()}
    else:
        drawn = grid._legend_data  # seaborn's own record of each hue level's artist
    labels = [label for label in (order if order is not None else drawn) if label in drawn]
    legend = grid.figure.legend(
        [drawn[label] for label in labels],
        labels,
        title=title,
        loc="center left",
        bbox_to_anchor=(1.0, 0.5),
        frameon=False,
    )
    grid._legend = legend  # what FacetGrid.legend returns


def composite_label(mode: str | None) -> str:
    """The label of the run's composite, ``composite`` in the assessment table, by its mode.

    Args:
        mode: the run's composite mode (``run.json``'s ``settings.mode``), or ``None`` when the
            run does not record it.

    Returns:
        ``"composite (MODE)"``, or ``"composite"`` without a mode.

    Example:
        >>> composite_label("switch"), composite_label(None)
        ('composite (switch)', 'composite')
    """
    return COMPOSITE if mode is None else f"{COMPOSITE} ({mode})"


def composite_mode(label: object) -> str | None:
    """The mode in a composite's label, ``composite (MODE)``; ``None`` for ``composite``.

    The inverse of :func:`composite_label`.

    Example:
        >>> composite_mode("composite (mixture)"), composite_mode("composite")
        ('mixture', None)

    Raises:
        ValueError: for a name that is not a composite's (:func:`is_composite`).
    """
    if not is_composite(label):
        raise ValueError(f"{label!r} is not a composite's label")
    text = str(label)
    return None if text == COMPOSITE else text[len(COMPOSITE) + 2 : -1]


def is_composite(name: object) -> bool:
    """Whether a policy (or a series) is a composite: ``composite`` or ``composite (MODE)``.

    Example:
        >>> [is_composite(name) for name in ("composite", "composite (mixture)", "R1")]
        [True, True, False]
    """
    text = str(name)
    return text == COMPOSITE or (text.startswith(f"{COMPOSITE} (") and text.endswith(")"))


def series_order(series: Iterable[str], mode: str | None = None) -> list[str]:
    """The assessment's series in the order they are drawn and tabled.

    The primitives (natural order), then the composites, the run's (labelled by
    :func:`composite_label` of ``mode``) first, then the primitive average.

    Example:
        >>> series_order(["composite (mixture)", "R10", "primitive average", "R2",
        ...               "composite (switch)"], "switch")
        ['R2', 'R10', 'composite (switch)', 'composite (mixture)', 'primitive average']
    """
    names = {str(name) for name in series}
    run = composite_label(mode)
    composites = sorted(
        (name for name in names if is_composite(name)),
        key=lambda name: (name != run, natural_key(name)),
    )
    policies = _natural_order(names - set(composites) - {PRIMITIVE_AVERAGE})
    return policies + composites + [PRIMITIVE_AVERAGE] * (PRIMITIVE_AVERAGE in names)


# --- figures ----------------------------------------------------------------------------------


def lane_use_plot(primitives: pd.DataFrame) -> sns.FacetGrid:
    """Lane use of the expert and the apprentice on each basis road, after the paper's figure 3.

    Figure 3(c) of Rosman & Ramamoorthy (ICRA 2010) shows, for the primitive learned on R3, the
    share of steps spent in each lane and the collisions. Here one small panel per primitive
    (R1 .. R8 in order) holds bars of lane use per lane, expert and apprentice side by side
    (hue = driver); each panel's **title** gives each driver's collisions per step.

    Args:
        primitives: the primitives table: ``primitive``, ``driver``, ``lane``, ``lane_use``,
            ``collisions_per_step``, one row per (primitive, driver, lane).

    Returns:
        The seaborn ``FacetGrid`` (its figure is ``grid.figure``).

    Raises:
        ValueError: when a column is missing or the table is empty.
    """
    _require(
        primitives,
        ("primitive", "driver", "lane", "lane_use", "collisions_per_step"),
        "the primitives table",
    )
    data = primitives.assign(
        primitive=primitives["primitive"].astype(str),
        driver=primitives["driver"].astype(str),
        lane=primitives["lane"].astype(int),
    )
    order = _natural_order(data["primitive"])
    drivers = [name for name in _DRIVERS if name in set(data["driver"])]
    drivers += _natural_order(set(data["driver"]) - set(_DRIVERS))
    lanes = sorted(set(data["lane"]))
    palette = dict(zip(drivers, sns.color_palette("deep", len(drivers)), strict=True))
    with sns.axes_style(_STYLE):
        grid = sns.catplot(
            data=data,
            kind="bar",
            x="lane",
            y="lane_use",
            hue="driver",
            col="primitive",
            col_order=order,
            col_wrap=min(4, len(order)),
            order=lanes,
            hue_order=drivers,
            palette=palette,
            errorbar=None,
            height=2.3,
            aspect=1.15,
            legend=False,
        )
    grid_legend(grid, "driver", drivers, colours=palette)
    collisions = data.groupby(["primitive", "driver"])["collisions_per_step"].first()
    for name, ax in grid.axes_dict.items():
        parts = [
            f"{driver} {collisions[(name, driver)]:.3f}"
            for driver in drivers
            if (name, driver) in collisions.index
        ]
        ax.set_title(f"{name}: collisions/step\n{', '.join(parts)}", fontsize=8)
        ax.set_ylim(0.0, 1.0)
    grid.set_axis_labels("lane", "share of steps")
    grid.figure.suptitle("Lane use per primitive, expert vs apprentice (after figure 3)", y=1.06)
    return grid


def running_window(iterations: int) -> int:
    """How many iterations the running mean of :func:`game_value_plot` spans by default.

    A twentieth of the iterations, at least one: 50 of the paper's 1,000.

    Example:
        >>> running_window(1000), running_window(100), running_window(10)
        (50, 5, 1)
    """
    return max(1, round(iterations / _RUNNING_SHARE))


def game_value_window(composition: pd.DataFrame, road: str) -> int:
    """The running mean's window :func:`game_value_plot` draws ``road`` with by default.

    :func:`running_window` of the most iterations a region of the road has.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table.
    """
    rows = _one_road(composition, road)
    return running_window(int(rows.groupby("region")["iteration"].nunique().max()))


def _running(values: np.ndarray, window: int, level: float) -> tuple[np.ndarray, np.ndarray]:
    """The centred running mean of ``values`` over ``window`` and its Student t half-width.

    At the ends the window holds fewer values, half the window (rounded up) at the least; a
    window of one gives the values themselves and no half-width.
    """
    if window == 1:
        return values, np.full(len(values), math.nan)
    least = max(1, min((window + 1) // 2, len(values)))
    rolling = pd.Series(values).rolling(window, center=True, min_periods=least)
    mean, std, count = rolling.mean(), rolling.std(), rolling.count()
    return mean.to_numpy(), _half_widths(std.to_numpy(), count.to_numpy(), level)


def game_value_plot(
    composition: pd.DataFrame, road: str, *, window: int | None = None, level: float = 0.95
) -> Axes:
    """The composite's game value over the iterations, per region, after figures 4(b) and 5(b).

    Figures 4(b) and 5(b) of Rosman & Ramamoorthy (ICRA 2010) show how the game value of each
    region rises over the 1,000 iterations of the game against nature. Each iteration's value
    is an estimate from a few games, so the raw series of the regions are a band of noise; one
    line per region (hue = region) is instead its running mean over ``window`` iterations
    centred on each (fewer at the ends, half the window at the least), and the shaded band the
    Student t confidence interval of that mean at ``level``, the window's iterations taken as
    independent estimates. The legend sits to the right of the axes, off the data.

    Args:
        composition: the composition table: ``road``, ``region``, ``iteration``, ``primitive``,
            ``weight``, ``game_value``.
        road: the road to draw, e.g. ``"fig4"``.
        window: the running mean's iterations (default: :func:`game_value_window`; 1
            draws the raw values, without a band).
        level: the band's confidence level.

    Returns:
        The ``Axes`` drawn on; its title states the window.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table; a
            :class:`~nature_game.base.errors.ParameterError` for a window that is not a
            positive integer.
    """
    rows = _one_road(composition, road)
    values = rows.drop_duplicates(["region", "iteration"])[["region", "iteration", "game_value"]]
    labels, order = _region_labels(values["region"])
    values = values.assign(region=labels).sort_values(["region", "iteration"])
    if window is None:
        window = game_value_window(rows, road)
    window = positive_integer("the running mean's window", window)
    palette = dict(zip(order, sns.color_palette("colorblind", len(order)), strict=True))
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(7.5, 4.0), layout="constrained")
    for region in order:
        part = values[values["region"] == region]
        iterations = part["iteration"].to_numpy()
        mean, half = _running(part["game_value"].to_numpy(dtype=float), window, level)
        ax.plot(iterations, mean, color=palette[region], label=region, linewidth=1.6)
        band = np.isfinite(half)
        if band.any():
            ax.fill_between(
                iterations[band],
                (mean - half)[band],
                (mean + half)[band],
                color=palette[region],
                alpha=0.2,
                linewidth=0,
            )
    ax.set_xlabel("iteration")
    ax.set_ylabel("game value")
    what = "game value" if window == 1 else f"running mean of {window} iterations"
    ax.set_title(f"Road {road}: {what} per region (after figures 4b/5b)")
    _legend_outside(ax, "region")
    return ax


def weights_plot(composites: pd.DataFrame, road: str) -> Axes:
    """The weights the composite plays per region, after figures 4(d) and 5(d).

    Figures 4(d) and 5(d) of Rosman & Ramamoorthy (ICRA 2010) show the weight of each basis
    primitive in the composite policy of each region. The weights drawn are the composite's
    own (``composites.parquet``, :attr:`nature_game.learning.composition.Run.composite`):
    Algorithm 2's ``return`` ``w(T+1)`` against a fixed nature, the time average
    ``(1/T) sum_t w(t)`` when nature learns, not the last logged iteration's ``w(T)``.
    Grouped bars: x = primitive (R1 .. R8), hue = region, the legend to the right of the axes.

    Args:
        composites: the composites' table: ``road``, ``region``, ``primitive``, ``weight``.
        road: the road to draw, e.g. ``"fig5"``.

    Returns:
        The ``Axes`` drawn on.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table.
    """
    rows = _one_road(composites, road, _COMPOSITES_COLUMNS, "the composites' table")
    rows = rows.assign(primitive=rows["primitive"].astype(str))
    title = f"Road {road}: the composite's weights (after figures 4d/5d)"
    return _weight_bars(rows, "primitive", title)


def nature_weights_plot(nature_log: pd.DataFrame, road: str) -> Axes:
    """Nature's weights per region when it learns: the time average of its strategies.

    With a nature learner (``--nature-learner``) nature mixes its strategies
    (``composition_nature.parquet``, the log of ``w_nature(t)``, ``t = 1..T``); what it
    plays against the composite is their time average ``(1/T) sum_t w_nature(t)``
    (:attr:`nature_game.learning.composition.Run.nature_composite`), drawn as grouped bars:
    x = nature's strategy (car strategy, ``+`` terrain strategy), hue = region.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table.
    """
    rows = _one_road(nature_log, road, _NATURE_COLUMNS, "nature's composition table")
    rows = (
        rows.assign(strategy=rows["strategy"].astype(str))
        .groupby(["region", "strategy"], as_index=False)["weight"]
        .mean()
    )
    title = f"Road {road}: nature's weights, averaged over the iterations"
    return _weight_bars(rows, "strategy", title)


def _weight_bars(rows: pd.DataFrame, x: str, title: str) -> Axes:
    """Grouped bars of ``weight``: x = ``x`` (natural order), hue = region, legend outside."""
    labels, order = _region_labels(rows["region"])
    rows = rows.assign(region=labels)
    names = _natural_order(rows[x])
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
        sns.barplot(
            data=rows,
            x=x,
            y="weight",
            hue="region",
            order=names,
            hue_order=order,
            palette=dict(zip(order, sns.color_palette("colorblind", len(order)), strict=True)),
            errorbar=None,
            ax=ax,
        )
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel(x)
    ax.set_ylabel("weight")
    if len(names) > 4:
        ax.tick_params(axis="x", labelrotation=30)
    ax.set_title(title)
    _legend_outside(ax, "region")
    return ax


def _road_order(roads: Iterable[str], road_lengths: Mapping[str, int] | None) -> list[str]:
    lengths = dict(road_lengths or {})
    known = sorted((road for road in set(roads) if road in lengths), key=lambda r: (lengths[r], r))
    unknown = sorted(road for road in set(roads) if road not in lengths)
    return known + unknown


def _assessment_series(assessment: pd.DataFrame, metric: str, mode: str | None) -> pd.DataFrame:
    """Per-seed values of every policy and of the primitive average: road, series, seed, value.

    The run's composite is labelled by ``mode`` (:func:`composite_label`); the primitive
    average is over the policies that are not composites.
    """
    data = assessment[["road", "policy", "seed", metric]].assign(
        road=assessment["road"].astype(str), policy=assessment["policy"].astype(str)
    )
    data = data.rename(columns={"policy": "series", metric: "value"})
    label = composite_label(mode)
    if label != COMPOSITE:
        names = set(data["series"])
        if label in names and COMPOSITE in names:
            raise ParameterError(
                f"the assessment table holds both {COMPOSITE!r} and {label!r}, but "
                f"{COMPOSITE!r} is the run's composite, of mode {mode!r}"
            )
        data["series"] = data["series"].replace({COMPOSITE: label})
    primitives = data[~data["series"].map(is_composite)]
    average = (
        primitives.groupby(["road", "seed"], as_index=False)["value"]
        .mean()
        .assign(series=PRIMITIVE_AVERAGE)
    )
    return pd.concat([data, average[data.columns]], ignore_index=True)


def assessment_summary(
    assessment: pd.DataFrame, metric: str, level: float = 0.95, *, mode: str | None = None
) -> pd.DataFrame:
    """Mean and confidence half-width over seeds of one metric, per road and policy.

    The series are the policies of the table (R1 .. R8, the composites) and ``"primitive
    average"``, the mean of the primitives (every policy but the composites, see
    :func:`is_composite`) per road and seed. Given the run's ``mode``, its composite
    (``composite`` in the table) is the series ``composite (MODE)``.

    Args:
        assessment: the assessment table: ``road``, ``policy``, ``seed``, ``steps``,
            ``deviations_per_step``, ``collisions_per_step``.
        metric: ``"deviations_per_step"`` or ``"collisions_per_step"``.
        level: the confidence level of :func:`confidence_interval`.
        mode: the run's composite mode (``run.json``'s ``settings.mode``), or ``None``.

    Returns:
        A frame with columns ``road``, ``series``, ``seeds``, ``mean``, ``half_width``.

    Raises:
        ValueError: for an unknown metric, a missing column or an empty table, or (a
            :class:`~nature_game.base.errors.ParameterError`) a table that holds both
            ``composite`` and ``composite (MODE)`` of the run's mode.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    _require(assessment, ("road", "policy", "seed", metric), "the assessment table")
    rows = []
    for (road, series), group in _assessment_series(assessment, metric, mode).groupby(
        ["road", "series"], sort=False
    ):
        mean, half_width = confidence_interval(group["value"], level)
        rows.append((road, series, group["seed"].nunique(), mean, half_width))
    return pd.DataFrame(rows, columns=["road", "series", "seeds", "mean", "half_width"])


def _panel_title(name: str) -> str:
    kind = "broad" if name in _BROAD else "narrow" if name in _NARROW else None
    return name if kind is None else f"{name} ({kind} basis road)"


def assessment_plot(
    assessment: pd.DataFrame,
    metric: str,
    road_lengths: Mapping[str, int] | None,
    *,
    mode: str | None = None,
) -> Figure:
    """One metric of every policy on the assessment roads, after the paper's figures 7 and 8.

    Figure 7 of Rosman & Ramamoorthy (ICRA 2010) plots the deviations from the paved road per
    step (``metric="deviations_per_step"``), figure 8 the collisions per step
    (``metric="collisions_per_step"``), of the eight primitives and the composite over 4,500
    steps on each assessment road, the roads sorted by increasing length. Ten series on one
    axes hide each other, so here each primitive has a panel of its own (small multiples, four
    to a row, the y axis shared), where it is drawn in its colour beside the composite(s) and
    the "primitive average" (the mean of the primitives per road and seed, dashed grey), which
    every panel repeats. The run's composite is solid black; a composite of another mode
    (``composite (MODE)`` in the table) dashed black with open diamonds. In each panel x =
    road, sorted by the length in ``road_lengths`` (ties in alphabetical order; a road without
    a length comes last, alphabetically). Points are means over seeds; error bars are 95%
    Student t confidence intervals over seeds (none with a single seed); the series are
    dodged a little sideways so that their error bars stay apart. The legend is to the right
    of the panels.

    Args:
        assessment: the assessment table: ``road``, ``policy``, ``seed``, ``steps``,
            ``deviations_per_step``, ``collisions_per_step``.
        metric: ``"deviations_per_step"`` (figure 7) or ``"collisions_per_step"`` (figure 8).
        road_lengths: road name -> number of rows (``run.json``'s ``road_lengths``), or None.
        mode: the run's composite mode: its composite is labelled ``composite (MODE)``
            (:func:`composite_label`); ``None`` leaves it ``composite``.

    Returns:
        The ``Figure``: ``figure.axes`` are the panels, one per primitive in order, each
        titled by it (one panel ``"composites"`` when the table holds no primitive), each with
        an ``errorbar`` container per series (labelled by the series); the x tick labels are
        the roads in the order drawn. The legend is ``figure.legends[0]``.

    Raises:
        ValueError: for an unknown metric, a missing column or an empty table.
    """
    summary = assessment_summary(assessment, metric, mode=mode)
    roads = _road_order(summary["road"], road_lengths)
    position = {road: index for index, road in enumerate(roads)}
    series = series_order(summary["series"], mode)
    composites = [name for name in series if is_composite(name)]
    shared = [name for name in series if name in composites or name == PRIMITIVE_AVERAGE]
    primitives = [name for name in series if name not in shared]
    panels = primitives or ["composites"]
    colours = _primitive_colours(primitives)
    styles = {name: _series_style(name, colours, composites) for name in series}
    columns = min(4, len(panels))
    rows_of_panels = -(-len(panels) // columns)
    with sns.axes_style(_STYLE):
        figure, axes = plt.subplots(
            rows_of_panels,
            columns,
            figsize=(3.3 * columns + 1.9, 2.5 * rows_of_panels + 0.6),
            sharex=True,
            sharey=True,
            squeeze=False,
            layout="constrained",
        )
    for ax in axes.flat[len(panels) :]:
        ax.remove()
    for panel, ax in zip(panels, axes.flat, strict=False):
        drawn = [name for name in series if name == panel or name in shared]
        offsets = np.linspace(-0.24, 0.24, len(drawn)) if len(drawn) > 1 else np.zeros(1)
        for offset, name in zip(offsets, drawn, strict=True):
            rows = summary[summary["series"] == name].copy()
            rows["x"] = rows["road"].map(position) + offset
            rows = rows.sort_values("x")
            ax.errorbar(
                rows["x"].to_numpy(),
                rows["mean"].to_numpy(),
                yerr=rows["half_width"].fillna(0.0).to_numpy(),
                label=name,
                capsize=2,
                **styles[name],
            )
        ax.set_title(_panel_title(panel), fontsize=9)
        ax.set_xticks(range(len(roads)), roads)
        ax.set_xlim(-0.6, len(roads) - 0.4)
        ax.tick_params(labelbottom=True)
    figure.supxlabel("road (sorted by increasing length)", fontsize=10)
    figure.supylabel(METRICS[metric], fontsize=10)
    handles = []
    if primitives:
        handles.append(
            Line2D(
                [],
                [],
                color="0.2",
                linewidth=1.4,
                marker="o",
                markersize=4,
                label="the panel's primitive",
            )
        )
    for name in shared:
        line = {key: value for key, value in styles[name].items() if key != "elinewidth"}
        handles.append(Line2D([], [], label=name, **line))
    figure.legend(handles=handles, title="series", loc="outside right upper", fontsize=8)
    which = {"deviations_per_step": "figure 7", "collisions_per_step": "figure 8"}[metric]
    figure.suptitle(
        f"{METRICS[metric].capitalize()}, by road: each primitive beside the composite "
        f"(after {which})"
    )
    return figure


def _series_style(
    name: str, colours: Mapping[str, object], composites: Sequence[str]
) -> dict[str, object]:
    """How a series of :func:`assessment_plot` is drawn.

    The run's composite (the first) solid black, another composite dashed black with open
    diamonds, the primitive average dashed grey, a primitive in its colour.
    """
    if composites and name == composites[0]:
        return {
            "color": "black",
            "linewidth": 1.6,
            "marker": "D",
            "markersize": 4.5,
            "zorder": 4,
            "elinewidth": 1.0,
        }
    if name in composites:
        return {
            "color": "black",
            "linewidth": 1.3,
            "linestyle": "--",
            "marker": "D",
            "markersize": 4.5,
            "markerfacecolor": "white",
            "zorder": 4,
            "elinewidth": 1.0,
        }
    if name == PRIMITIVE_AVERAGE:
        return {
            "color": "0.5",
            "linewidth": 1.4,
            "linestyle": "--",
            "marker": "s",
            "markersize": 3.5,
            "zorder": 3,
        }
    return {  # on top: the panel is about it
        "color": colours[name],
        "linewidth": 1.8,
        "marker": "o",
        "markersize": 4.5,
        "zorder": 5,
    }


@dataclass(frozen=True)
class MWALSpread:
    """How MWAL's game value varies over the later half of its iterations (:func:`mwal_spread`).

    Attributes:
        after: the iterations counted are those after ``after``, half of each primitive's last.
        low: the smallest value over them, of every primitive.
        high: the largest.
        spread: the pooled standard deviation of the value over them, each primitive's about
            its own mean (NaN when no primitive has two of them).
        distance: the largest ``|value - 1/2|`` over them (:data:`MWAL_REFERENCE`).
    """

    after: float
    low: float
    high: float
    spread: float
    distance: float


def mwal_spread(mwal: pd.DataFrame) -> MWALSpread:
    """The spread of MWAL's game value once it has settled: over the later half of the iterations.

    Each primitive's iterations after half its last (16 .. 30 of 30) are counted; ``spread``
    is the pooled standard deviation ``sqrt(sum_p sum_t (v_pt - mean_p)^2 / sum_p (n_p - 1))``,
    what the value varies by from one iteration to the next about each primitive's level.

    Args:
        mwal: MWAL's log: ``primitive``, ``iteration``, ``value`` (and the others).

    Returns:
        The spread, range and largest distance from 1/2 of those values.

    Raises:
        ValueError: when a column is missing or the table is empty.

    Example:
        >>> log = pd.DataFrame({"primitive": ["R1"] * 4, "iteration": [1, 2, 3, 4],
        ...                     "value": [0.40, 0.45, 0.501, 0.499]})
        >>> spread = mwal_spread(log)
        >>> spread.after, round(spread.spread, 6), round(spread.distance, 6)
        (2.0, 0.001414, 0.001)
    """
    _require(mwal, ("primitive", "iteration", "value"), "the MWAL table")
    values = mwal.drop_duplicates(["primitive", "iteration"])[["primitive", "iteration", "value"]]
    last = values.groupby("primitive")["iteration"].transform("max")
    late = values[values["iteration"] > last / 2]
    groups = late.groupby("primitive")["value"]
    squares = float((late["value"] - groups.transform("mean")).pow(2).sum())
    freedom = int((groups.count() - 1).sum())
    return MWALSpread(
        after=float(last.max()) / 2,
        low=float(late["value"].min()),
        high=float(late["value"].max()),
        spread=math.sqrt(squares / freedom) if freedom > 0 else math.nan,
        distance=float((late["value"] - MWAL_REFERENCE).abs().max()),
    )


def mwal_plot(mwal: pd.DataFrame) -> Figure:
    """MWAL's game value over its iterations, one line per primitive, at two scales.

    The paper learns each primitive of its figure 3 with MWAL (Syed & Schapire), a game over
    the features ``i`` with ``G(i, mu^(t))`` in ``[0, 1]``; the game's value over MWAL's
    iterations (the log's ``value`` column) shows whether the learner has converged. The
    value is 1/2 where the apprentice's feature expectations equal the expert's
    (:data:`MWAL_REFERENCE`, dashed), and it stays within a few thousandths of it, so an
    axis fitted to the data makes noise look like dynamics. The left panel shows the
    game's whole scale, ``[0, 1]``; the right one zooms in, with a grey band of 1/2 plus or
    minus twice the spread of the later iterations (:func:`mwal_spread`), and its y axis holds
    the data, the band and 1/2. One line per primitive (hue = primitive, the same colours as
    in :func:`assessment_plot`); the legend is to the right of the zoomed panel.

    Args:
        mwal: MWAL's log: ``primitive``, ``iteration``, ``feature``, ``weight``, ``mu``,
            ``mu_expert``, ``game``, ``value``.

    Returns:
        The ``Figure``: ``figure.axes[0]`` the whole scale, ``figure.axes[1]`` the zoom.

    Raises:
        ValueError: when a column is missing or the table is empty.
    """
    _require(mwal, ("primitive", "iteration", "value"), "the MWAL table")
    spread = mwal_spread(mwal)
    values = mwal.drop_duplicates(["primitive", "iteration"])[["primitive", "iteration", "value"]]
    values = values.assign(primitive=values["primitive"].astype(str)).sort_values(
        ["primitive", "iteration"]
    )
    order = _natural_order(values["primitive"])
    with sns.axes_style(_STYLE):
        figure, (whole, zoom) = plt.subplots(
            1, 2, figsize=(10.0, 4.0), width_ratios=(1.0, 2.0), layout="constrained"
        )
    for ax in (whole, zoom):
        sns.lineplot(
            data=values,
            x="iteration",
            y="value",
            hue="primitive",
            hue_order=order,
            palette=_primitive_colours(order),
            errorbar=None,
            legend=ax is zoom,
            ax=ax,
        )
        ax.axhline(
            MWAL_REFERENCE,
            color="black",
            linestyle="--",
            linewidth=1.0,
            zorder=1,
            label="1/2: apprentice = expert",
        )
        ax.set_xlabel("MWAL iteration")
        ax.set_ylabel("game value")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    whole.set_ylim(0.0, 1.0)
    whole.set_title("the game's whole scale, [0, 1]", fontsize=10)
    low = min(float(values["value"].min()), MWAL_REFERENCE)
    high = max(float(values["value"].max()), MWAL_REFERENCE)
    if math.isfinite(spread.spread):
        band = _MWAL_BAND * spread.spread
        zoom.axhspan(
            MWAL_REFERENCE - band,
            MWAL_REFERENCE + band,
            color="0.6",
            alpha=0.25,
            linewidth=0,
            zorder=0,
            label=f"1/2 ± {_MWAL_BAND:g} × spread ({spread.spread:.1e})",
        )
        low, high = min(low, MWAL_REFERENCE - band), max(high, MWAL_REFERENCE + band)
    margin = 0.05 * (high - low) or 1e-4
    zoom.set_ylim(low - margin, high + margin)
    zoom.set_title("zoomed in; grey: 1/2 ± twice the later iterations' spread", fontsize=10)
    _legend_outside(zoom, "primitive", fontsize=8)
    figure.suptitle("MWAL: game value per primitive over the iterations")
    return figure
