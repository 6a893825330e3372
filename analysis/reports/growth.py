"""The report of ``nature-game grow``: the double oracle's rounds beside the paper's composite.

The content of ``DIR/report.html`` (and ``report.md``) that ``grow`` writes beside
``growth.parquet`` (:data:`nature_game.learning.growth.GROWTH_COLUMNS`): one figure of the
composite's guaranteed value and of the driver's best response to nature's restricted mixture
(``upper``) over the rounds, with the game's minimax value and the paper's composite of the
starting primitives as lines; one of the exploitability on a log scale against ``epsilon``; and
the rounds as a table (:mod:`nature_game.learning.growth` says what each column is).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

from analysis.reports.document import (
    Block,
    Figure,
    Heading,
    Paragraph,
    Table,
    draw_figure,
    format_floats,
)
from nature_game.learning.growth import GROWTH_COLUMNS

__all__ = ["growth_blocks"]


def _values_plot(table: pd.DataFrame, paper_value: float) -> Any:
    long = table.melt(
        id_vars="round",
        value_vars=["value", "upper"],
        var_name="series",
        value_name="normalised value",
    ).replace({"value": "composite vs nature's best response", "upper": "driver's best response"})
    fig, ax = plt.subplots(figsize=(7, 3.6))
    sns.lineplot(long, x="round", y="normalised value", hue="series", marker="o", ax=ax)
    ax.axhline(table["minimax"].iloc[0], color="black", linestyle="--", label="minimax value")
    ax.axhline(paper_value, color="grey", linestyle=":", label="paper's composite")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
    return fig


def _gap_plot(table: pd.DataFrame, epsilon: float) -> Any:
    fig, ax = plt.subplots(figsize=(7, 3))
    shown = table["exploitability"].clip(lower=1e-12)
    ax.semilogy(table["round"], shown, marker="o", label="exploitability")
    ax.axhline(epsilon, color="black", linestyle="--", label="epsilon")
    ax.set_xlabel("round")
    ax.set_ylabel("minimax - value")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
    return fig


def growth_blocks(
    road: str,
    table: pd.DataFrame,
    paper: Mapping[str, Any],
    settings: Mapping[str, Any],
    *,
    converged: bool,
) -> list[Block]:
    """The report's blocks (see the module docstring).

    Args:
        road: the road's name, for the title.
        table: ``growth.parquet``'s rounds.
        paper: :attr:`nature_game.learning.growth.Growth.paper`.
        settings: the growth's ``budget, gamma, epsilon, rounds``.
        converged: whether the exploitability fell to ``epsilon``.
    """
    last = table.iloc[-1]
    added = [name for name in table["added_driver"] if name]
    state = "fell to" if converged else "did not fall to"
    figures: list[Figure] = [
        draw_figure(
            "growth_values",
            "The composite's value against nature's exact best response (what it guarantees) "
            "and the driver's best response to nature's restricted mixture, by round; the "
            "game's minimax value between them, and the paper's composite of the starting "
            "primitives.",
            lambda: _values_plot(table, float(paper["value"])),
        ),
        draw_figure(
            "growth_exploitability",
            "The composite's exploitability (minimax value minus its guaranteed value) by "
            "round, on a log scale, against epsilon.",
            lambda: _gap_plot(table, float(settings["epsilon"])),
        ),
    ]
    weights = ", ".join(f"{name} {w:.3f}" for name, w in paper["weights"].items())
    return [
        Heading(1, f"A basis that grows on {road}"),
        Paragraph(
            f"The double oracle over the primitives and nature's strategies, at budget "
            f"{settings['budget']} and gamma {settings['gamma']}: {len(table)} round(s); the "
            f"exploitability {state} epsilon {settings['epsilon']} "
            f"({float(last['exploitability']):.6f} in the last round). The composite's "
            f"guaranteed value is {float(last['value']):.6f} against the minimax value "
            f"{float(last['minimax']):.6f}; primitives added: {', '.join(added) or 'none'}."
        ),
        Paragraph(
            f"The paper's composite of the starting primitives (the state-weighted mixture "
            f"with the meta-game's weights, {weights}) guarantees {float(paper['value']):.6f}: "
            f"exploitability {float(paper['exploitability']):.6f}."
        ),
        *figures,
        Heading(2, "The rounds", "rounds"),
        Table(
            format_floats(table[list(GROWTH_COLUMNS)], 6),
            "One row per round (growth.parquet).",
        ),
    ]
