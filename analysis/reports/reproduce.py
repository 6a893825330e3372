"""The report of a run: one self-contained HTML page (and the same in Markdown).

``nature-game reproduce --out DIR`` writes its results as tidy tables in ``DIR`` and then calls
:func:`write_report`, which reads whichever of them exist, draws the figures after the paper's
figures 3, 4, 5, 7 and 8 (:mod:`analysis.reports.plots`) and writes

* ``DIR/report.html``: one page that opens offline, every figure embedded as a base64 PNG, no
  external style sheet, script, font or link;
* ``DIR/report.md``: the same content in Markdown, the figures saved in ``DIR/figures/`` and
  linked relatively.

The tables (a partial run may lack some; its section then says "not in this run"):

========================  ===================================================================
``primitives.parquet``    one row per (primitive, driver, lane): ``primitive``, ``driver``
                          (``expert`` or ``apprentice``), ``lane``, ``lane_use``,
                          ``collisions_per_step``
``composition.parquet``   one row per (road, region, iteration, primitive): ``road``,
                          ``region``, ``iteration``, ``primitive``, ``weight``, ``game_value``
                          (Algorithm 2's log: ``w(1) .. w(T)`` and each iteration's value)
``composites.parquet``    one row per (road, region, primitive): ``road``, ``region``,
                          ``primitive``, ``weight``, the weights the composite plays
                          (``nature_game.learning.composition.Run.composite``: ``w(T+1)``
                          against a fixed nature, the time average of ``w(1) .. w(T)`` when
                          nature learns)
``assessment.parquet``    one row per (road, policy, seed): ``road``, ``policy``, ``seed``,
                          ``steps``, ``deviations_per_step``, ``collisions_per_step``
``mwal.parquet``          one row per (primitive, iteration, feature): ``primitive``,
                          ``iteration``, ``feature``, ``weight``, ``mu``, ``mu_expert``,
                          ``game``, ``value``
``run.json``              ``seed``, ``quick``, ``version``, ``road_lengths`` (road -> rows),
                          ``stages`` (stage -> seconds), and any other keys; ``settings``
                          (setting -> value), when there, holds ``mode``, the mode of the
                          assessment's ``composite`` (``switch`` or ``mixture``)
========================  ===================================================================

A results directory that does not exist, a table that cannot be read, lacks a column, holds a
column of the wrong kind or repeats a key raise :class:`ReportError`, naming the file and the
problem. The report is written to a temporary file and renamed into place, so a failure never
leaves a half-written ``report.html``.

A directory that holds a tournament (``tournament.json``, written by ``nature-game tournament``
or ``nature-game selfplay``) gets that run's report instead (:mod:`analysis.reports.tournament`);
``nature-game report DIR`` calls :func:`write_report` for any of the three.

This module holds the content of the report only; the blocks it is made of, their rendering to
HTML and Markdown, the atomic writes and the checked reading of tables are generic, in
:mod:`analysis.reports.document` (:class:`ReportError` is defined there and importable from here).

Example:
    >>> from analysis.reports.reproduce import write_report
    >>> write_report("results")  # doctest: +SKIP
    PosixPath('results/report.html')
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from os import PathLike
from pathlib import Path
from typing import Any

import pandas as pd

import scenarios
from analysis.reports.claims import ALPHA, CLAIM_COLUMNS, check_claims, verdict_counts
from analysis.reports.document import (
    INTEGER,
    NUMBER,
    TEXT,
    Block,
    Heading,
    Paragraph,
    PendingFigure,
    ReportError,
    Table,
    check_column,
    draw_pending,
    format_floats,
    number,
    read_json_object,
    read_table,
    with_ci,
    write_document,
)
from analysis.reports.plots import (
    METRICS,
    PRIMITIVE_AVERAGE,
    assessment_plot,
    assessment_summary,
    composite_mode,
    confidence_interval,
    game_value_plot,
    game_value_window,
    is_composite,
    lane_use_plot,
    mwal_plot,
    mwal_spread,
    natural_key,
    nature_weights_plot,
    series_order,
    weights_plot,
)
from analysis.reports.tournament import write_tournament_report
from analysis.tournaments.store import MANIFEST
from nature_game.base.checks import is_number
from nature_game.base.errors import NatureGameError
from nature_game.base.workers import TaskPool
from nature_game.learning.composition import MODES

__all__ = [
    "TABLES",
    "ReportError",
    "Results",
    "confidence_interval",
    "load_results",
    "write_report",
]

#: Every table of a run: its file name, its columns and the kind each holds, and its key.
TABLES: dict[str, tuple[str, dict[str, str], tuple[str, ...]]] = {
    "primitives": (
        "primitives.parquet",
        {
            "primitive": TEXT,
            "driver": TEXT,
            "lane": INTEGER,
            "lane_use": NUMBER,
            "collisions_per_step": NUMBER,
        },
        ("primitive", "driver", "lane"),
    ),
    "composition": (
        "composition.parquet",
        {
            "road": TEXT,
            "region": INTEGER,
            "iteration": INTEGER,
            "primitive": TEXT,
            "weight": NUMBER,
            "game_value": NUMBER,
        },
        ("road", "region", "iteration", "primitive"),
    ),
    "composites": (
        "composites.parquet",
        {"road": TEXT, "region": INTEGER, "primitive": TEXT, "weight": NUMBER},
        ("road", "region", "primitive"),
    ),
    "composition_nature": (
        "composition_nature.parquet",
        {
            "road": TEXT,
            "region": INTEGER,
            "iteration": INTEGER,
            "strategy": TEXT,
            "weight": NUMBER,
            "game_value": NUMBER,
        },
        ("road", "region", "iteration", "strategy"),
    ),
    "assessment": (
        "assessment.parquet",
        {
            "road": TEXT,
            "policy": TEXT,
            "seed": INTEGER,
            "steps": INTEGER,
            "deviations_per_step": NUMBER,
            "collisions_per_step": NUMBER,
        },
        ("road", "policy", "seed"),
    ),
    "exploitability": (
        "exploitability.parquet",
        {
            "road": TEXT,
            "policy": TEXT,
            "budget": NUMBER,
            "gamma": NUMBER,
            "value_reference": NUMBER,
            "value_best_response": NUMBER,
            "exploitability": NUMBER,
            "residual": NUMBER,
        },
        ("road", "policy", "budget"),
    ),
    "mwal": (
        "mwal.parquet",
        {
            "primitive": TEXT,
            "iteration": INTEGER,
            "feature": TEXT,
            "weight": NUMBER,
            "mu": NUMBER,
            "mu_expert": NUMBER,
            "game": NUMBER,
            "value": NUMBER,
        },
        ("primitive", "iteration", "feature"),
    ),
}
_RUN_FILE = "run.json"
_RUN_KEYS = ("seed", "quick", "version", "road_lengths", "stages")
_NOT_IN_RUN = "not in this run"
#: The roads whose composition the report draws, and the paper figure each follows.
_FIGURE_ROADS = {"fig4": "4", "fig5": "5"}
#: The stage that reads each of the run's settings (``run.json``'s ``settings``, the fields of
#: ``nature_game.learning.pipeline.Settings``), in the order the settings table groups them;
#: a setting not listed is shown under "other".
_SETTING_STAGES = {
    "every stage": ("seed", "features", "gamma", "nature"),
    "demonstrate": ("expert_epsilon", "demo_games", "demo_steps"),
    "train": (
        "mwal_iterations",
        "solver",
        "epsilon",
        "mc_games",
        "mc_credit",
        "mc_sweeps",
        "mc_warm_sweeps",
        "mc_resolution",
        "mu_games",
        "eval_games",
        "eval_steps",
    ),
    "compose": (
        "compose_iterations",
        "compose_games",
        "compose_steps",
        "driver_learner",
        "nature_learner",
        "regions",
    ),
    "compose, assess": ("mode",),
    "assess": ("assess_steps", "assess_seeds"),
}
#: How the composite drives a region in each of its modes (``nature_game.learning.composition``).
_MODE_MEANING = {
    "switch": "at each region's entry it draws a primitive from the region's weights and "
    "follows it through the region",
    "mixture": "in each state it plays the paper's state-weighted mixture of the primitives' "
    "actions, p~_kj = sum_i w_i p^i_kj p^i_k",
}


@dataclass(frozen=True)
class Results:
    """The tables of a run, as read by :func:`load_results`; a missing table is ``None``.

    Attributes:
        directory: the results directory.
        run: the metadata of ``run.json``.
        primitives: ``primitives.parquet``.
        composition: ``composition.parquet``.
        composites: ``composites.parquet``.
        composition_nature: ``composition_nature.parquet``, nature's log when it learns
            (a run with a fixed nature has none, and the report does not miss it).
        assessment: ``assessment.parquet``.
        exploitability: ``exploitability.parquet`` (``assess --exploitability``; a run
            without it is not said to miss it).
        mwal: ``mwal.parquet``.
    """

    directory: Path
    run: dict[str, Any] | None = None
    primitives: pd.DataFrame | None = field(default=None, repr=False)
    composition: pd.DataFrame | None = field(default=None, repr=False)
    composites: pd.DataFrame | None = field(default=None, repr=False)
    composition_nature: pd.DataFrame | None = field(default=None, repr=False)
    assessment: pd.DataFrame | None = field(default=None, repr=False)
    exploitability: pd.DataFrame | None = field(default=None, repr=False)
    mwal: pd.DataFrame | None = field(default=None, repr=False)

    def settings(self) -> dict[str, Any]:
        """The run's settings (``run.json``'s ``settings``); empty when it records none."""
        settings = (self.run or {}).get("settings")
        return settings if isinstance(settings, dict) else {}

    def mode(self) -> str | None:
        """The mode of the run's composite (``settings.mode``), or ``None`` when not recorded.

        The assessment table's ``composite`` drives in this mode; a composite of the other
        mode assessed beside it is ``composite (MODE)``.
        """
        return self.settings().get("mode")

    def road_lengths(self) -> dict[str, int]:
        """Road name -> rows: ``run.json``'s ``road_lengths``, else the built-in roads' lengths.

        Returns:
            The lengths of the roads of the assessment table (and any ``run.json`` lists);
            a road that neither knows is left out.
        """
        lengths = {
            str(road): int(rows) for road, rows in (self.run or {}).get("road_lengths", {}).items()
        }
        roads = set() if self.assessment is None else set(self.assessment["road"])
        for road in sorted(roads - set(lengths)):
            length = _builtin_length(road)
            if length is not None:
                lengths[road] = length
        return lengths


def _builtin_length(road: str) -> int | None:

    try:
        return int(scenarios.get(road).length)
    except (NatureGameError, OSError):
        return None


# --- reading ----------------------------------------------------------------------------------


def load_results(results_dir: str | PathLike[str]) -> Results:
    """Read and check the tables of a results directory.

    Args:
        results_dir: the directory ``nature-game reproduce --out`` wrote.

    Returns:
        The tables that exist, checked against their schemas (see the module docstring).

    Raises:
        ReportError: when the directory does not exist, or a table cannot be read, lacks a
            column, holds a column of the wrong kind or repeats a key; the message names the
            file and the problem.
    """
    directory = Path(results_dir)
    if not directory.exists():
        raise ReportError(f"results directory {directory} does not exist")
    if not directory.is_dir():
        raise ReportError(f"results directory {directory} is not a directory")
    tables = {name: read_table(directory / spec[0], *spec[1:]) for name, spec in TABLES.items()}
    _check_composites(directory, tables["composition"], tables["composites"])
    return Results(directory=directory, run=_read_run(directory / _RUN_FILE), **tables)


def _check_composites(
    directory: Path, composition: pd.DataFrame | None, composites: pd.DataFrame | None
) -> None:
    """Refuse composites whose roads and regions are not those of the composition's log.

    The report shows each region's iterations and game values (the log) beside the weights
    its composite plays (``composites.parquet``); a region in one table only is a mismatch.
    """
    if composition is None or composites is None:
        return
    places = {
        name: set(map(tuple, table[["road", "region"]].drop_duplicates().to_numpy().tolist()))
        for name, table in (("composition", composition), ("composites", composites))
    }
    odd = [
        f"{road} region {region} only in {name}.parquet"
        for name, other in (("composites", "composition"), ("composition", "composites"))
        for road, region in sorted(places[name] - places[other], key=_place_key)
    ]
    if odd:
        shown = "; ".join(odd[:3]) + (f"; and {len(odd) - 3} more" if len(odd) > 3 else "")
        raise ReportError(
            f"{directory / TABLES['composites'][0]}: its roads and regions are not those of "
            f"composition.parquet ({shown})"
        )


def _place_key(place: tuple[str, int]) -> tuple[tuple[object, ...], int]:
    return natural_key(place[0]), int(place[1])


def _read_run(path: Path) -> dict[str, Any] | None:
    run = read_json_object(path)
    if run is None:
        return None
    missing = [key for key in _RUN_KEYS if key not in run]
    if missing:
        raise ReportError(f"{path}: lacks the key(s) {', '.join(map(repr, missing))}")
    for key in ("road_lengths", "stages"):
        entries = run[key]
        if not isinstance(entries, dict) or not all(map(is_number, entries.values())):
            raise ReportError(f"{path}: {key!r} should map names to numbers, not {entries!r}")
    settings = run.get("settings", {})
    if not isinstance(settings, dict):
        raise ReportError(f"{path}: 'settings' should map names to values, not {settings!r}")
    mode = settings.get("mode")
    if mode is not None and mode not in MODES:
        raise ReportError(
            f"{path}: the composite's mode (settings 'mode') should be one of "
            f"{', '.join(MODES)}, not {mode!r}"
        )
    return run


# --- the content, as blocks rendered to HTML and to Markdown ----------------------------------


def _run_blocks(results: Results) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Run", "run")]
    run = results.run
    if run is None:
        return [*blocks, Paragraph(f"Run metadata (`{_RUN_FILE}`): {_NOT_IN_RUN}.")]
    rows = [(key, _show(run[key])) for key in ("seed", "quick", "version")]
    lengths = sorted(run["road_lengths"].items(), key=lambda item: (item[1], natural_key(item[0])))
    rows.append(("road_lengths", ", ".join(f"{road}: {rows}" for road, rows in lengths)))
    settings = results.settings()
    rows += [
        (key, _show(value))
        for key, value in run.items()
        if key not in _RUN_KEYS and not (key == "settings" and settings)
    ]
    blocks.append(
        Table(pd.DataFrame(rows, columns=["key", "value"]), f"The run's metadata (`{_RUN_FILE}`).")
    )
    if settings:
        blocks.append(
            Table(
                _settings_table(settings),
                f"The run's settings (`{_RUN_FILE}`'s `settings`), grouped by the stage that "
                "reads them: every stage; demonstrate (the expert's games); train (MWAL and its "
                "solver); compose (Algorithm 2); assess. — is none.",
            )
        )
    stages = pd.DataFrame(
        [(str(name), float(seconds)) for name, seconds in run["stages"].items()],
        columns=["stage", "seconds"],
    )
    if not stages.empty:
        total = pd.DataFrame([("total", stages["seconds"].sum())], columns=stages.columns)
        stages = pd.concat([stages, total], ignore_index=True)
        stages["seconds"] = stages["seconds"].map(lambda seconds: f"{seconds:.1f}")
        blocks.append(Table(stages, "Time taken by each stage of the run, in seconds."))
    return blocks


def _show(value: object) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def _settings_table(settings: Mapping[str, Any]) -> pd.DataFrame:
    """One row per setting: the stage that reads it, its name and its value.

    The stages in the order of :data:`_SETTING_STAGES` (a setting it does not list under
    "other", last), the settings in the run's order within each; ``None`` stays missing (—).
    """
    stage_of = {name: stage for stage, names in _SETTING_STAGES.items() for name in names}
    stages = [*_SETTING_STAGES, "other"]
    rows = [
        (stage_of.get(name, "other"), name, None if value is None else _show(value))
        for name, value in settings.items()
    ]
    rows.sort(key=lambda row: stages.index(row[0]))  # stable: the run's order within a stage
    return pd.DataFrame(rows, columns=["stage", "setting", "value"])


def _primitives_blocks(results: Results) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Primitives (figure 3)", "primitives")]
    table = results.primitives
    if table is None:
        return [*blocks, Paragraph(f"Primitives (`primitives.parquet`): {_NOT_IN_RUN}.")]
    if table.empty:
        return [*blocks, Paragraph("`primitives.parquet` has no rows.")]
    blocks.append(
        PendingFigure(
            "fig3_lane_use",
            "After the paper's figure 3(c): the share of steps spent in each lane (lanes "
            "numbered from 0, left to right) by the expert and by the apprentice, the "
            "primitive MWAL learned from the expert, on each basis road R1 .. R8. Each "
            "panel's title gives each driver's collisions per step.",
            partial(lane_use_plot, table),
        )
    )
    wide = table.pivot_table(
        index=["primitive", "driver"], columns="lane", values="lane_use", aggfunc="first"
    )
    wide.columns = [f"lane {lane}" for lane in wide.columns]
    wide["collisions/step"] = table.groupby(["primitive", "driver"])["collisions_per_step"].first()
    wide = wide.reset_index()
    wide = wide.sort_values(
        ["primitive", "driver"],
        key=lambda column: column.map(natural_key if column.name == "primitive" else _driver_rank),
    )
    blocks.append(
        Table(
            format_floats(wide),
            "Lane use (share of steps per lane) and collisions per step of the expert and the "
            "apprentice, per primitive.",
        )
    )
    return blocks


def _driver_rank(driver: str) -> tuple[int, str]:
    return ({"expert": 0, "apprentice": 1}.get(driver, 2), driver)


def _composition_blocks(results: Results) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Composition (figures 4 and 5)", "composition")]
    table = results.composition
    if table is None:
        return [*blocks, Paragraph(f"Composition (`composition.parquet`): {_NOT_IN_RUN}.")]
    if table.empty:
        return [*blocks, Paragraph("`composition.parquet` has no rows.")]
    composites = results.composites
    blocks.append(Paragraph(_weights_modes(results)))
    if composites is None:
        blocks.append(Paragraph(f"The composite's weights (`composites.parquet`): {_NOT_IN_RUN}."))
    whose = _weights_whose(results)
    played = _played_weights(results)
    for road, figure in _FIGURE_ROADS.items():
        blocks.append(Heading(3, f"Road {road} (figure {figure})", f"road-{road}"))
        if road not in set(table["road"]):
            blocks.append(Paragraph(f"Road {road}: {_NOT_IN_RUN}."))
            continue
        blocks.append(
            PendingFigure(
                f"fig{figure}b_game_value_{road}",
                f"After the paper's figure {figure}(b): the game value of {whose} in each "
                f"region of road {road} over the iterations of the game against nature, "
                f"{_running_mean_text(game_value_window(table, road))}",
                partial(game_value_plot, table[table["road"] == road], road),
            )
        )
        if composites is None:
            continue
        blocks.append(
            PendingFigure(
                f"fig{figure}d_weights_{road}",
                f"After the paper's figure {figure}(d): the weight of each primitive in "
                f"{whose} in each region of road {road}, the weights it plays "
                f"(`composites.parquet`): {played}.",
                partial(weights_plot, composites, road),
            )
        )
        nature = results.composition_nature
        if nature is not None and road in set(nature["road"]):
            blocks.append(
                PendingFigure(
                    f"fig{figure}e_nature_{road}",
                    f"Nature's weights in each region of road {road}, when it learns "
                    f"(`composition_nature.parquet`): each of its strategies' weight "
                    "averaged over the iterations, the mixture nature plays against the "
                    "composite.",
                    partial(nature_weights_plot, nature, road),
                )
            )
    blocks.append(Heading(3, "Final weights on every composed road", "final-weights"))
    caption = (
        "Per road and region: the number of iterations and the game value at the first and at "
        "the final iteration (`composition.parquet`)"
    )
    if composites is not None:
        caption += (
            f", the weight of each primitive in the composite ({played}; `composites.parquet`) "
            "and the primitive of largest weight"
        )
    blocks.append(Table(format_floats(_final_weights(table, composites), 3), caption + "."))
    return blocks


def _played_weights(results: Results) -> str:
    """Which weights the composite plays (``Run.composite``), by the run's nature when known."""
    settings = results.settings()
    if "nature_learner" not in settings:
        return (
            "Algorithm 2's return w(T+1) against a fixed nature, the time average "
            "(1/T) sum_t w(t) when nature learns"
        )
    learner = settings["nature_learner"]
    if learner is None:
        return "Algorithm 2's return w(T+1), nature fixed"
    return f"the time average (1/T) sum_t w(t), nature learning with `{learner}`"


def _weights_modes(results: Results) -> str:
    """Which composite mode the run's composite drives in, and whether its weights depend on it.

    A run without ``settings.regions`` composed each region alone (the only way before the
    setting was added).
    """
    mode = results.mode()
    if mode is None:
        return (
            f"The run's `{_RUN_FILE}` does not record the composite's mode (no `settings`), so "
            "this report cannot say in which mode its composite drives."
        )
    text = (
        f"The run's composite drives in `{mode}` mode (`{_RUN_FILE}`'s `settings.mode`): "
        f"{_MODE_MEANING[mode]}. The game value is Algorithm 2's E[R(psi~, Q)] = sum_i w_i "
        "E[R(psi_i, Q)], the primitives' rewards mixed by the weights."
    )
    if results.settings().get("regions", "isolated") == "isolated":
        return text + (
            " Each region's weights were learned on the region alone, as a road of its own, so "
            "they do not depend on the mode: a composite of either mode drives with them."
        )
    return text + (
        " Each region's weights were learned where it lies on the road, the regions before it "
        f"driven by the composite in `{mode}` mode, so they are the `{mode}` composite's; a "
        "composite of the other mode in the assessment drives with the same weights."
    )


def _weights_whose(results: Results) -> str:
    """Whose weights figures 4 and 5 show: the composite, by the run's mode when it is known."""
    mode = results.mode()
    return "the composite" if mode is None else f"the composite (`{mode}` mode, the run's)"


def _running_mean_text(window: int) -> str:
    """What :func:`game_value_plot` draws with ``window``, for a caption."""
    if window == 1:
        return "iteration by iteration (too few iterations for a running mean)."
    return (
        f"as a running mean over {window} iterations (a twentieth of them) centred on each "
        "(fewer at the ends), shaded with its 95% Student t confidence band (the window's "
        "iterations taken as independent estimates)."
    )


def _final_weights(table: pd.DataFrame, composites: pd.DataFrame | None) -> pd.DataFrame:
    """The final-weights table: one row per road and region of the log ``table``.

    Its iterations and its first and final game values come from Algorithm 2's log; the
    weight of each primitive, and the primitive of largest weight, from ``composites`` (the
    weights the composite plays), left out when ``None``.
    """
    by = ["road", "region"]
    last = table.groupby(by)["iteration"].transform("max")
    first = table.groupby(by)["iteration"].transform("min")
    final = table[table["iteration"] == last]
    summary = pd.DataFrame(
        {
            "iterations": final.groupby(by)["iteration"].first(),
            "game value (first)": table[table["iteration"] == first]
            .groupby(by)["game_value"]
            .first(),
            "game value (final)": final.groupby(by)["game_value"].first(),
        }
    )
    if composites is not None:
        weights = composites.pivot_table(
            index=by, columns="primitive", values="weight", aggfunc="first"
        )
        weights = weights[sorted(weights.columns, key=natural_key)]
        summary = summary.join(weights)
        summary["largest weight"] = weights.idxmax(axis=1)
    summary = summary.reset_index()
    return summary.sort_values(
        by,
        key=lambda column: column.map(natural_key) if column.name == "road" else column,
    ).reset_index(drop=True)


def _assessment_blocks(results: Results) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Assessment (figures 7 and 8)", "assessment")]
    table = results.assessment
    if table is None:
        return [*blocks, Paragraph(f"Assessment (`assessment.parquet`): {_NOT_IN_RUN}.")]
    if table.empty:
        return [*blocks, Paragraph("`assessment.parquet` has no rows.")]
    lengths = results.road_lengths()
    mode = results.mode()
    seeds = table["seed"].nunique()
    steps = ", ".join(str(value) for value in sorted(set(table["steps"])))
    summaries = {metric: assessment_summary(table, metric, mode=mode) for metric in METRICS}
    composites = [
        name
        for name in series_order(summaries["deviations_per_step"]["series"], mode)
        if is_composite(name)
    ]
    blocks.append(Paragraph(_assessed_composites(composites)))
    for metric, (figure, name) in {
        "deviations_per_step": ("7", "deviations from the paved road"),
        "collisions_per_step": ("8", "collisions"),
    }.items():
        blocks.append(
            PendingFigure(
                f"fig{figure}_{metric.removesuffix('_per_step')}",
                f"After the paper's figure {figure}: {name} per step ({steps} steps per "
                "road, policy and seed) on the assessment roads, sorted by increasing length: "
                f"one panel per primitive, each beside {_drawn_composites(composites)}the "
                f"primitive average (dashed grey). Points are means over {seeds} seed(s); "
                "error bars are 95% Student t confidence intervals over seeds (none with one "
                "seed).",
                partial(assessment_plot, table, metric, lengths, mode=mode),
            )
        )
    for metric, summary in summaries.items():
        blocks.append(Paragraph(_composite_verdict(summary, metric, mode)))
        blocks.append(
            Table(
                _assessment_table(summary, table, lengths, mode),
                f"Mean {METRICS[metric]} over seeds ± the half-width of its 95% Student t "
                "confidence interval (no half-width with one seed), per road (sorted by "
                "length) and policy, the composites named by their mode; 'primitive average' "
                "is the mean of the primitives per road and seed.",
            )
        )
    exploited = results.exploitability
    if exploited is not None and not exploited.empty:
        wide = exploited.assign(exploitability=_exploitability_cells(exploited)).pivot_table(
            index=["road", "budget"],
            columns="policy",
            values="exploitability",
            aggfunc="first",
            sort=False,
        )
        wide = wide[sorted(wide.columns, key=natural_key)].reset_index()
        blocks.append(
            Table(
                format_floats(wide, 4),
                "Exploitability per road and budget (`exploitability.parquet`, exact): each "
                "policy's normalised discounted value (gamma "
                f"{', '.join(map(str, sorted(set(exploited['gamma']))))}) against the paper's "
                "mixture at p = budget, less its value against nature's exact best response "
                "in the class of that budget. The switch composite, whose action depends on "
                "the primitive it drew, is bracketed (low to high): a nature that sees only "
                "the state takes at least the low end, and none takes more than the high end "
                "(a nature that also sees the draw).",
            )
        )
    return blocks


def _exploitability_cells(exploited: pd.DataFrame) -> pd.Series:
    """Each row's exploitability as the report shows it: its number, or a bracket.

    Where ``exploitability_low`` and ``exploitability_high`` differ (the switch composite:
    :func:`nature_game.learning.assessment.exploitabilities`), the cell is "low to high";
    a table written before the bracket has neither column, and shows the numbers alone.
    """
    cells = exploited["exploitability"].map(lambda value: number(value, 4))
    ends = ("exploitability_low", "exploitability_high")
    if not set(ends) <= set(exploited.columns):
        return cells
    low, high = (
        check_column("exploitability.parquet", end, NUMBER, exploited[end]).map(
            lambda value: number(value, 4)
        )
        for end in ends
    )
    bracket = low != high
    cells[bracket] = low[bracket] + " to " + high[bracket]
    return cells


def _composite_name(label: str) -> str:
    """A composite's name in running text: "the `switch` composite", or "the composite"."""
    mode = composite_mode(label)
    return "the composite" if mode is None else f"the `{mode}` composite"


def _assessed_composites(composites: list[str]) -> str:
    """Which composites the assessment holds, the run's first, and what each mode does."""
    if not composites:
        return "The assessment holds no composite."
    parts = []
    for position, label in enumerate(composites):
        mode = composite_mode(label)
        whose = "the run's" if position == 0 else "beside it"
        if mode is None:
            parts.append(f"`{label}` ({whose}; the run does not record its mode)")
        else:
            parts.append(f"`{label}` ({whose}: {_MODE_MEANING[mode]})")
    same = ", with the same weights" if len(composites) > 1 else ""
    return f"The assessment drives {len(composites)} composite(s){same}: " + "; ".join(parts) + "."


def _drawn_composites(composites: list[str]) -> str:
    """The composites as figures 7 and 8 draw them (:func:`assessment_plot`), for a caption."""
    styles = ["the run's, solid black", *["dashed black, open diamonds"] * len(composites)]
    drawn = [
        f"{_composite_name(label)} ({style})"
        for label, style in zip(composites, styles, strict=False)
    ]
    return "".join(f"{text}, " for text in drawn) + ("and " if drawn else "")


def _assessment_table(
    summary: pd.DataFrame, table: pd.DataFrame, lengths: Mapping[str, int], mode: str | None
) -> pd.DataFrame:
    cells = summary.assign(
        cell=[
            with_ci(mean, half)
            for mean, half in zip(summary["mean"], summary["half_width"], strict=True)
        ]
    ).pivot(index="road", columns="series", values="cell")
    roads = sorted(cells.index, key=lambda road: (road not in lengths, lengths.get(road, 0), road))
    cells = cells.loc[roads, series_order(cells.columns, mode)]
    cells.insert(0, "length", [str(lengths[road]) if road in lengths else "?" for road in roads])
    cells.insert(1, "seeds", table.groupby("road")["seed"].nunique().loc[roads].astype(str))
    cells.columns.name = None
    return cells.reset_index()


def _composite_verdict(summary: pd.DataFrame, metric: str, mode: str | None) -> str:
    means = summary.pivot(index="road", columns="series", values="mean")
    composites = [name for name in series_order(means.columns, mode) if is_composite(name)]
    if not composites or PRIMITIVE_AVERAGE not in means:
        return f"{METRICS[metric].capitalize()}: the composite or the primitives are missing."
    sentences = []
    for label in composites:
        both = means[[label, PRIMITIVE_AVERAGE]].dropna()
        below = both[label] < both[PRIMITIVE_AVERAGE]
        roads = sorted(both.index, key=natural_key)
        others = [road for road in roads if not below[road]]
        text = (
            f"{_composite_name(label)}'s mean is below the primitive average's on "
            f"{int(below.sum())} of {len(roads)} road(s)"
        )
        sentences.append(text + (f" (not on {', '.join(others)})" if others else ""))
    return f"{METRICS[metric].capitalize()}: " + "; ".join(sentences) + "."


def _mwal_blocks(results: Results) -> list[Block]:
    blocks: list[Block] = [Heading(2, "MWAL convergence", "mwal")]
    table = results.mwal
    if table is None:
        return [*blocks, Paragraph(f"MWAL's log (`mwal.parquet`): {_NOT_IN_RUN}.")]
    if table.empty:
        return [*blocks, Paragraph("`mwal.parquet` has no rows.")]
    blocks.append(
        PendingFigure("mwal_convergence", _mwal_caption(table), partial(mwal_plot, table))
    )
    rows = []
    for primitive, log in table.groupby("primitive"):
        first, last = log["iteration"].min(), log["iteration"].max()
        final = log[log["iteration"] == last]
        gap = (final["mu"] - final["mu_expert"]).abs()
        rows.append(
            (
                primitive,
                int(last),
                float(log.loc[log["iteration"] == first, "value"].iloc[0]),
                float(final["value"].iloc[0]),
                float(gap.max()),
                str(final.loc[gap.idxmax(), "feature"]),
            )
        )
    summary = pd.DataFrame(
        rows,
        columns=[
            "primitive",
            "iterations",
            "value (first)",
            "value (final)",
            "max |mu - mu_expert| (final)",
            "at feature",
        ],
    )
    summary = summary.sort_values("primitive", key=lambda column: column.map(natural_key))
    blocks.append(
        Table(
            format_floats(summary),
            "Per primitive: MWAL's iterations, the game value at the first and the final "
            "iteration, and the largest gap between the apprentice's and the expert's feature "
            "expectations at the final iteration.",
        )
    )
    return blocks


def _mwal_caption(table: pd.DataFrame) -> str:
    """The MWAL figure's caption: its two scales and how much the settled value varies."""
    spread = mwal_spread(table)
    text = (
        "MWAL's game value over its iterations, one line per primitive: on the left on the "
        "game's whole scale, [0, 1]; on the right zoomed in. The value is 1/2 (dashed) where "
        "the apprentice's feature expectations equal the expert's. Over the later half of the "
        f"iterations (after iteration {spread.after:g}) every primitive's value lies in "
        f"[{spread.low:.4f}, {spread.high:.4f}], within {spread.distance:.1e} of 1/2"
    )
    if math.isnan(spread.spread):
        return text + "; too few iterations to measure their spread."
    return text + (
        f"; their spread, the pooled standard deviation over those iterations about each "
        f"primitive's own level, is {spread.spread:.1e}, and the grey band is 1/2 ± twice that."
    )


#: The claims' columns the report shows: all but ``held`` (the verdict says it), in words last.
_SHOWN_CLAIM_COLUMNS = (*(c for c in CLAIM_COLUMNS if c not in ("held", "measured")), "measured")


def _claims_blocks(results: Results) -> list[Block]:

    claims = check_claims(
        {
            "primitives": results.primitives,
            "composition": results.composition,
            "composites": results.composites,
            "assessment": results.assessment,
        }
    )
    blocks: list[Block] = [Heading(2, "The paper's claims", "claims")]
    if claims.empty:
        return [*blocks, Paragraph(f"The tables the claims need are {_NOT_IN_RUN}.")]
    counts = claims["verdict"].value_counts()
    blocks.append(
        Paragraph(
            f"Of {len(claims)} checks, {counts.get('holds', 0)} hold, {counts.get('fails', 0)} "
            f"fail and {counts.get('undecided', 0)} are undecided. Each claim of the paper is a "
            f"statistic tested one-sided at level {ALPHA} on this run's games and iterations "
            "(`analysis/reports/claims.py`, stated in `docs/reproduction.md`); what one run "
            "measures once is undecided here, and `nature-game claims` judges every claim over "
            "many seeds. Nothing is tuned, and a claim that does not hold is shown as it is."
        )
    )
    blocks.append(
        Table(verdict_counts(claims), "How many places each claim holds, fails or is undecided in.")
    )
    blocks.append(
        Table(
            format_floats(claims[list(_SHOWN_CLAIM_COLUMNS)]),
            f"Every check: where, the verdict, the statistic with its {1 - ALPHA:g} one-sided "
            "bounds, the p-value, the replicates it was tested on, and what was measured.",
        )
    )
    return blocks


def _blocks(results: Results, name: str) -> list[Block]:
    return [
        Heading(1, "nature-game: reproduction report"),
        Paragraph(
            "Rosman & Ramamoorthy (ICRA 2010), A Game-Theoretic Procedure for Learning "
            f"Hierarchically Structured Strategies: the results in `{name}`."
        ),
        *_run_blocks(results),
        *_primitives_blocks(results),
        *_composition_blocks(results),
        *_assessment_blocks(results),
        *_mwal_blocks(results),
        *_claims_blocks(results),
    ]


def write_report(
    results_dir: str | PathLike[str], *, name: str | None = None, pool: TaskPool | None = None
) -> Path:
    """Write ``report.html`` (and ``report.md``, ``figures/*.png``) for a results directory.

    A directory that holds a tournament's manifest (``tournament.json``: ``nature-game
    tournament`` or ``nature-game selfplay`` wrote it) gets the tournament's or self-play
    run's report, :func:`analysis.reports.tournament.write_tournament_report`; any other, the
    report of a reproduce run, below.

    The reproduce report reads whichever tables of the run exist (see the module docstring),
    draws every figure it can (after the paper's figures 3, 4, 5, 7 and 8, and MWAL's
    convergence) and writes one self-contained HTML page, every figure embedded as a base64
    PNG, with sections: run metadata and settings; primitives; composition on ``fig4`` and
    ``fig5`` (the game value from Algorithm 2's log, ``composition.parquet``; the weights the
    composite plays, ``composites.parquet``) with a table of the final weights on every
    composed road; assessment; MWAL convergence; the paper's claims. The composites are
    named by their mode (``composite (switch)``, ``composite (mixture)``;
    :func:`analysis.reports.plots.composite_label`) wherever the run records its mode. A section
    whose table is missing says so in one line. The same content goes to ``report.md``, with
    the figures in ``figures/``. Every figure is closed once encoded. Each file is written to a
    temporary file in its directory and renamed into place, ``report.html`` last.

    Args:
        results_dir: the directory ``nature-game reproduce --out`` (or ``tournament``,
            ``selfplay``) wrote the tables to.
        name: what the report calls the results (default: the directory's name; ``reproduce``
            builds its results in a temporary directory and passes the final one's).
        pool: draw the reproduce report's figures on these worker processes, all at once
            (:func:`~analysis.reports.document.draw_pending`; ``reproduce`` passes the pool
            of its stages); without one they are drawn here, in turn. The files are the same.

    Returns:
        The path of ``report.html``.

    Raises:
        ReportError: when the directory does not exist, a table is unreadable or malformed
            (the message names the file and the problem), or a tournament is unfinished.
        analysis.tournaments.store.ResultsDirectoryError: when a tournament's file is missing
            or corrupt (naming it).
    """
    directory = Path(results_dir)
    if (directory / MANIFEST).is_file():
        return write_tournament_report(directory, name=name)
    results = load_results(directory)
    blocks = draw_pending(_blocks(results, name or results.directory.name), pool)
    return write_document(results.directory, blocks)
