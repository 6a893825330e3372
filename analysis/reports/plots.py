"""Figures after Rosman & Ramamoorthy (ICRA 2010), drawn from the tidy tables of a run.

Each function takes the tidy frame(s) that ``nature-game reproduce`` writes (their schemas are
in :mod:`analysis.reports.reproduce`) and returns the seaborn ``FacetGrid`` or the matplotlib
``Axes`` it
drew on, in a new figure; it never shows, prints or closes anything. The caller owns the figure
and closes it (``plt.close(ax.figure)`` or ``plt.close(grid.figure)``).

* :func:`lane_use_plot` follows the paper's figure 3(c): lane use of expert and apprentice on
  each basis road, with their collisions per step;
* :func:`game_value_plot` follows figures 4(b) and 5(b): the composite's game value per region
  over the iterations of the game against nature;
* :func:`weights_plot` follows figures 4(d) and 5(d): the final weights of the primitives in
  each region;
* :func:`assessment_plot` follows figures 7 (deviations from the paved road per step) and 8
  (collisions per step) on the assessment roads sorted by length;
* :func:`mwal_plot` shows MWAL's game value over its iterations, one line per primitive.

matplotlib's ``Agg`` backend is selected when this module is imported, so that everything works
without a display.

:func:`confidence_interval` (Student t, :mod:`analysis.stats`) gives the error bars of
:func:`assessment_plot` and the confidence intervals of the report's tables.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
from matplotlib.axes import Axes

from analysis.stats import confidence_interval, t_quantile

__all__ = [
    "COMPOSITE",
    "METRICS",
    "PRIMITIVE_AVERAGE",
    "assessment_plot",
    "assessment_summary",
    "confidence_interval",
    "game_value_plot",
    "lane_use_plot",
    "mwal_plot",
    "natural_key",
    "t_quantile",
    "weights_plot",
]

#: The composite policy's name in the assessment table.
COMPOSITE = "composite"
#: The name of the series that averages the primitives in :func:`assessment_plot`.
PRIMITIVE_AVERAGE = "primitive average"
#: The assessment metrics and how their axes are labelled.
METRICS: dict[str, str] = {
    "deviations_per_step": "deviations from the paved road per step",
    "collisions_per_step": "collisions per step",
}
#: The paper's "broad" basis roads (docs/game.md); the others are "narrow".
_BROAD = frozenset({"R1", "R2", "R4", "R5"})
#: The drivers of the primitives table, in the order they are drawn.
_DRIVERS = ("expert", "apprentice")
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


def _one_road(composition: pd.DataFrame, road: str) -> pd.DataFrame:
    _require(
        composition,
        ("road", "region", "iteration", "primitive", "weight", "game_value"),
        "the composition table",
    )
    rows = composition[composition["road"].astype(str) == str(road)]
    if rows.empty:
        roads = ", ".join(_natural_order(composition["road"]))
        raise ValueError(f"road {road!r} is not in the composition table (it has: {roads})")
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
            palette=dict(zip(drivers, sns.color_palette("deep", len(drivers)), strict=True)),
            errorbar=None,
            height=2.3,
            aspect=1.15,
            legend_out=True,
        )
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
    grid.figure.suptitle("Lane use per primitive, expert vs apprentice (after figure 3)", y=1.03)
    return grid


def game_value_plot(composition: pd.DataFrame, road: str) -> Axes:
    """The composite's game value over the iterations, per region, after figures 4(b) and 5(b).

    Figures 4(b) and 5(b) of Rosman & Ramamoorthy (ICRA 2010) show how the game value of each
    region rises over the 1,000 iterations of the game against nature. One line per region
    (hue = region).

    Args:
        composition: the composition table: ``road``, ``region``, ``iteration``, ``primitive``,
            ``weight``, ``game_value``.
        road: the road to draw, e.g. ``"fig4"``.

    Returns:
        The ``Axes`` drawn on.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table.
    """
    rows = _one_road(composition, road)
    values = rows.drop_duplicates(["region", "iteration"])[["region", "iteration", "game_value"]]
    labels, order = _region_labels(values["region"])
    values = values.assign(region=labels).sort_values(["region", "iteration"])
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
        sns.lineplot(
            data=values,
            x="iteration",
            y="game_value",
            hue="region",
            hue_order=order,
            palette=dict(zip(order, sns.color_palette("colorblind", len(order)), strict=True)),
            errorbar=None,
            ax=ax,
        )
    ax.set_xlabel("iteration")
    ax.set_ylabel("game value")
    ax.set_title(f"Road {road}: game value per region (after figures 4b/5b)")
    ax.legend(title="region", loc="best")
    return ax


def weights_plot(composition: pd.DataFrame, road: str) -> Axes:
    """The final weights of the primitives per region, after figures 4(d) and 5(d).

    Figures 4(d) and 5(d) of Rosman & Ramamoorthy (ICRA 2010) show the weight of each basis
    primitive in the composite policy of each region at the last iteration. Grouped bars: x =
    primitive (R1 .. R8), hue = region. The last iteration is taken per region.

    Args:
        composition: the composition table: ``road``, ``region``, ``iteration``, ``primitive``,
            ``weight``, ``game_value``.
        road: the road to draw, e.g. ``"fig5"``.

    Returns:
        The ``Axes`` drawn on.

    Raises:
        ValueError: when a column is missing or ``road`` is not in the table.
    """
    rows = _one_road(composition, road)
    last = rows.groupby("region")["iteration"].transform("max")
    final = rows[rows["iteration"] == last]
    labels, order = _region_labels(final["region"])
    final = final.assign(region=labels, primitive=final["primitive"].astype(str))
    primitives = _natural_order(final["primitive"])
    iterations = sorted(set(final["iteration"].astype(int)))
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
        sns.barplot(
            data=final,
            x="primitive",
            y="weight",
            hue="region",
            order=primitives,
            hue_order=order,
            palette=dict(zip(order, sns.color_palette("colorblind", len(order)), strict=True)),
            errorbar=None,
            ax=ax,
        )
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("primitive")
    ax.set_ylabel("weight")
    when = ", ".join(map(str, iterations))
    ax.set_title(f"Road {road}: weights at the final iteration ({when}) (after figures 4d/5d)")
    ax.legend(title="region", loc="best")
    return ax


def _road_order(roads: Iterable[str], road_lengths: Mapping[str, int] | None) -> list[str]:
    lengths = dict(road_lengths or {})
    known = sorted((road for road in set(roads) if road in lengths), key=lambda r: (lengths[r], r))
    unknown = sorted(road for road in set(roads) if road not in lengths)
    return known + unknown


def _assessment_series(assessment: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per-seed values of every policy and of the primitive average: road, series, seed, value."""
    data = assessment[["road", "policy", "seed", metric]].assign(
        road=assessment["road"].astype(str), policy=assessment["policy"].astype(str)
    )
    data = data.rename(columns={"policy": "series", metric: "value"})
    primitives = data[data["series"] != COMPOSITE]
    average = (
        primitives.groupby(["road", "seed"], as_index=False)["value"]
        .mean()
        .assign(series=PRIMITIVE_AVERAGE)
    )
    return pd.concat([data, average[data.columns]], ignore_index=True)


def assessment_summary(assessment: pd.DataFrame, metric: str, level: float = 0.95) -> pd.DataFrame:
    """Mean and confidence half-width over seeds of one metric, per road and policy.

    The series are the policies of the table (R1 .. R8, composite) and ``"primitive average"``,
    the mean of the primitives (every policy but the composite) per road and seed.

    Args:
        assessment: the assessment table: ``road``, ``policy``, ``seed``, ``steps``,
            ``deviations_per_step``, ``collisions_per_step``.
        metric: ``"deviations_per_step"`` or ``"collisions_per_step"``.
        level: the confidence level of :func:`confidence_interval`.

    Returns:
        A frame with columns ``road``, ``series``, ``seeds``, ``mean``, ``half_width``.

    Raises:
        ValueError: for an unknown metric, a missing column or an empty table.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    _require(assessment, ("road", "policy", "seed", metric), "the assessment table")
    rows = []
    for (road, series), group in _assessment_series(assessment, metric).groupby(
        ["road", "series"], sort=False
    ):
        mean, half_width = confidence_interval(group["value"], level)
        rows.append((road, series, group["seed"].nunique(), mean, half_width))
    return pd.DataFrame(rows, columns=["road", "series", "seeds", "mean", "half_width"])


def _series_order(series: Iterable[str]) -> list[str]:
    names = set(series)
    policies = _natural_order(names - {COMPOSITE, PRIMITIVE_AVERAGE})
    return policies + [name for name in (COMPOSITE, PRIMITIVE_AVERAGE) if name in names]


def assessment_plot(
    assessment: pd.DataFrame, metric: str, road_lengths: Mapping[str, int] | None
) -> Axes:
    """One metric of every policy on the assessment roads, after the paper's figures 7 and 8.

    Figure 7 of Rosman & Ramamoorthy (ICRA 2010) plots the deviations from the paved road per
    step (``metric="deviations_per_step"``), figure 8 the collisions per step
    (``metric="collisions_per_step"``), of the eight primitives and the composite over 4,500
    steps on each assessment road, the roads sorted by increasing length. Here: x = road,
    sorted by the length in ``road_lengths`` (ties in alphabetical order; a road without a
    length comes last, alphabetically); one series per policy (the broad primitives R1, R2, R4,
    R5 in solid lines, the narrow ones dotted), the composite in a thick black line, and the
    "primitive average" (the mean of the primitives per road and seed) dashed grey. Points are
    means over seeds; error bars are 95% Student t confidence intervals over seeds (none with
    a single seed). The series are dodged a little sideways so that their error bars stay
    apart.

    Args:
        assessment: the assessment table: ``road``, ``policy``, ``seed``, ``steps``,
            ``deviations_per_step``, ``collisions_per_step``.
        metric: ``"deviations_per_step"`` (figure 7) or ``"collisions_per_step"`` (figure 8).
        road_lengths: road name -> number of rows (``run.json``'s ``road_lengths``), or None.

    Returns:
        The ``Axes`` drawn on; its x tick labels are the roads in the order drawn.

    Raises:
        ValueError: for an unknown metric, a missing column or an empty table.
    """
    summary = assessment_summary(assessment, metric)
    roads = _road_order(summary["road"], road_lengths)
    position = {road: index for index, road in enumerate(roads)}
    series = _series_order(summary["series"])
    colours = _primitive_colours([name for name in series if name not in _SPECIAL])
    offsets = np.linspace(-0.3, 0.3, len(series)) if len(series) > 1 else np.zeros(1)
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(9.0, 4.8), layout="constrained")
    for offset, name in zip(offsets, series, strict=True):
        rows = summary[summary["series"] == name].copy()
        rows["x"] = rows["road"].map(position) + offset
        rows = rows.sort_values("x")
        errors = rows["half_width"].fillna(0.0).to_numpy()
        ax.errorbar(
            rows["x"].to_numpy(),
            rows["mean"].to_numpy(),
            yerr=errors,
            label=name,
            capsize=2,
            **_series_style(name, colours),
        )
    ax.set_xticks(range(len(roads)), roads)
    ax.set_xlim(-0.6, len(roads) - 0.4)
    ax.set_xlabel("road (sorted by increasing length)")
    ax.set_ylabel(METRICS[metric])
    figure = {"deviations_per_step": "figure 7", "collisions_per_step": "figure 8"}[metric]
    ax.set_title(f"{METRICS[metric].capitalize()} per road and policy (after {figure})")
    ax.legend(title="policy", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return ax


_SPECIAL = frozenset({COMPOSITE, PRIMITIVE_AVERAGE})


def _series_style(name: str, colours: Mapping[str, object]) -> dict[str, object]:
    if name == COMPOSITE:
        return {
            "color": "black",
            "linewidth": 2.8,
            "marker": "D",
            "markersize": 7,
            "zorder": 5,
            "elinewidth": 1.6,
        }
    if name == PRIMITIVE_AVERAGE:
        return {
            "color": "0.45",
            "linewidth": 2.0,
            "linestyle": "--",
            "marker": "s",
            "markersize": 5,
            "zorder": 4,
        }
    return {
        "color": colours[name],
        "linewidth": 1.0,
        "linestyle": "-" if name in _BROAD else ":",
        "marker": "o",
        "markersize": 3.5,
        "alpha": 0.85,
        "zorder": 3,
    }


def mwal_plot(mwal: pd.DataFrame) -> Axes:
    """MWAL's game value over its iterations, one line per primitive.

    The paper learns each primitive of its figure 3 with MWAL (Syed & Schapire), a game over
    the features ``i`` with ``G(i, mu^(t))`` in ``[0, 1]``; the game's value over MWAL's
    iterations (the log's ``value`` column) shows whether the learner has converged. One line
    per primitive (hue = primitive, the same colours as in :func:`assessment_plot`).

    Args:
        mwal: MWAL's log: ``primitive``, ``iteration``, ``feature``, ``weight``, ``mu``,
            ``mu_expert``, ``game``, ``value``.

    Returns:
        The ``Axes`` drawn on.

    Raises:
        ValueError: when a column is missing or the table is empty.
    """
    _require(mwal, ("primitive", "iteration", "value"), "the MWAL table")
    values = mwal.drop_duplicates(["primitive", "iteration"])[["primitive", "iteration", "value"]]
    values = values.assign(primitive=values["primitive"].astype(str)).sort_values(
        ["primitive", "iteration"]
    )
    order = _natural_order(values["primitive"])
    with sns.axes_style(_STYLE):
        fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
        sns.lineplot(
            data=values,
            x="iteration",
            y="value",
            hue="primitive",
            hue_order=order,
            palette=_primitive_colours(order),
            errorbar=None,
            ax=ax,
        )
    ax.set_xlabel("MWAL iteration")
    ax.set_ylabel("game value")
    ax.set_title("MWAL: game value per primitive over the iterations")
    ax.legend(title="primitive", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return ax
