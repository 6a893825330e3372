"""The paper's claims, checked on a run's tables.

Each claim of Rosman & Ramamoorthy's section III that ``docs/reproduction.md`` pins is
turned into a test on the tidy tables of ``nature-game reproduce``, with the
threshold written in its statement; :func:`check_claims` returns one row per
claim (and road or region where a claim is about each of them): whether it
held, and what was measured. Nothing here is tuned: a claim that does not hold
is reported as it is. A claim the tables cannot speak to (a road with fewer regions, a
library without the primitives a claim is about, an assessment without the composite) is
left out, not guessed.

The swings of figure 5: ``R4`` and ``R7`` swing left (their paved lanes move
to the left as the driver goes up the road), like ``MEANDER_L``; ``R5`` and
``R8`` swing right, like ``MEANDER_R``. The broad primitives are ``R1``,
``R2``, ``R4``, ``R5`` and the narrow ones ``R3``, ``R6``, ``R7``, ``R8``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

__all__ = ["CLAIM_COLUMNS", "check_claims"]

#: The columns of :func:`check_claims`' frame.
CLAIM_COLUMNS = ("figure", "claim", "where", "held", "measured")

_BROAD = ("R1", "R2", "R4", "R5")
_NARROW = ("R3", "R6", "R7", "R8")
_LEFT, _RIGHT = ("R4", "R7"), ("R5", "R8")
#: How far (total variation) two mixtures may be apart and still be "similar".
SIMILAR = 0.1
#: How far (total variation) the apprentice's lane use may be from the expert's and be "close".
CLOSE = 0.15
#: The long assessment roads, and how high the composite must rank on them ("among the best").
LONG_ROADS, TOP = ("j", "k"), 3


def _tv(p: np.ndarray, q: np.ndarray) -> float:
    return float(0.5 * np.abs(np.asarray(p) - np.asarray(q)).sum())


def _final_weights(composition: pd.DataFrame, road: str) -> pd.DataFrame:
    frame = composition[composition["road"] == road]
    last = frame[frame["iteration"] == frame["iteration"].max()]
    return last.pivot(index="region", columns="primitive", values="weight")


def _figure3(primitives: pd.DataFrame) -> list[tuple]:
    rows = []
    r3 = primitives[primitives["primitive"] == "R3"]
    if r3.empty or set(r3["driver"]) != {"apprentice", "expert"}:
        return rows
    use = r3.pivot(index="driver", columns="lane", values="lane_use")
    apprentice, expert = use.loc["apprentice"].to_numpy(), use.loc["expert"].to_numpy()
    share = float(apprentice[1] + apprentice[3])
    rows.append(
        (
            "3",
            "the R3 primitive uses lanes 1 and 3 for most of its steps (> 50%)",
            "R3",
            share > 0.5,
            f"lanes 1 and 3: {share:.1%} of steps",
        )
    )
    distance = _tv(apprentice, expert)
    rows.append(
        (
            "3",
            f"its lane use is close to the expert's (total variation < {CLOSE})",
            "R3",
            distance < CLOSE,
            f"total variation {distance:.3f}",
        )
    )
    collisions = r3.groupby("driver")["collisions_per_step"].first()
    rows.append(
        (
            "3",
            "it has somewhat more collisions than the expert",
            "R3",
            bool(collisions["apprentice"] > collisions["expert"]),
            f"apprentice {collisions['apprentice']:.4f}, expert {collisions['expert']:.4f} "
            "per step",
        )
    )
    return rows


def _rises(composition: pd.DataFrame, road: str, figure: str) -> list[tuple]:
    frame = composition[composition["road"] == road]
    values = frame.groupby(["region", "iteration"])["game_value"].first().unstack(0)
    tenth = max(1, len(values) // 10)
    rows = []
    for region in values.columns:
        first, last = values[region].head(tenth).mean(), values[region].tail(tenth).mean()
        rows.append(
            (
                figure,
                "the game value rises over the iterations (last tenth above first)",
                f"{road} region {region}",
                bool(last > first),
                f"first tenth {first:.4f}, last tenth {last:.4f}",
            )
        )
    return rows


def _similar(
    weights: pd.DataFrame,
    pairs: list[tuple[int, int]],
    other: tuple[int, int],
    road: str,
    figure: str,
) -> list[tuple]:
    rows = []
    if not set(other) <= set(weights.index):
        return rows
    contrast = _tv(weights.loc[other[0]], weights.loc[other[1]])
    for a, b in pairs:
        if not {a, b} <= set(weights.index):
            continue
        distance = _tv(weights.loc[a], weights.loc[b])
        rows.append(
            (
                figure,
                f"regions of the same shape get similar mixtures (total variation < {SIMILAR})",
                f"{road} regions {a} and {b}",
                distance < SIMILAR,
                f"total variation {distance:.3f} (regions {other[0]} and {other[1]}, of "
                f"different shapes: {contrast:.3f})",
            )
        )
    return rows


def _swings(weights: pd.DataFrame) -> list[tuple]:
    rows = []
    if not set(_LEFT + _RIGHT) <= set(weights.columns):
        return rows
    for region in weights.index:
        left = float(weights.loc[region, list(_LEFT)].sum())
        right = float(weights.loc[region, list(_RIGHT)].sum())
        swings_left = region % 2 == 0  # fig5: MEANDER_L, MEANDER_R, MEANDER_L, MEANDER_R
        held = left > right if swings_left else right > left
        shape = "left-swinging (MEANDER_L)" if swings_left else "right-swinging (MEANDER_R)"
        lean = "left-swinging R4, R7" if swings_left else "right-swinging R5, R8"
        rows.append(
            (
                "5",
                f"a {shape} region leans on the {lean} more than on the others' swing",
                f"fig5 region {region}",
                held,
                f"weight on R4+R7 {left:.3f}, on R5+R8 {right:.3f}",
            )
        )
    return rows


def _figure7(assessment: pd.DataFrame) -> list[tuple]:
    means = assessment.groupby(["road", "policy"])["deviations_per_step"].mean().unstack()
    primitives = [c for c in means.columns if c != "composite"]
    rows = []
    if "composite" not in means.columns or not primitives:
        return rows
    for road in means.index:
        average = means.loc[road, primitives].mean()
        composite = means.loc[road, "composite"]
        rows.append(
            (
                "7",
                "the composite deviates less than the average of the eight primitives",
                road,
                bool(composite < average),
                f"composite {composite:.3f}, primitives' average {average:.3f} per step",
            )
        )
    for road in LONG_ROADS:
        if road in means.index:
            rank = int(means.loc[road].rank(method="min")["composite"])
            rows.append(
                (
                    "7",
                    f"on the long roads the composite is among the best (rank <= {TOP} "
                    f"of {len(means.columns)})",
                    road,
                    rank <= TOP,
                    f"rank {rank}",
                )
            )
    return rows


def _figure8(assessment: pd.DataFrame) -> list[tuple]:
    means = assessment.groupby(["road", "policy"])["collisions_per_step"].mean().unstack()
    rows = []
    if not {"composite", *_BROAD, *_NARROW} <= set(means.columns):
        return rows
    for road in means.index:
        broad = means.loc[road, list(_BROAD)].mean()
        narrow = means.loc[road, list(_NARROW)].mean()
        composite = means.loc[road, "composite"]
        rows.append(
            (
                "8",
                "the broad primitives collide less than the narrow ones",
                road,
                bool(broad < narrow),
                f"broad {broad:.4f}, narrow {narrow:.4f} per step",
            )
        )
        low, high = sorted((broad, narrow))
        rows.append(
            (
                "8",
                "the composite lies between the two bands",
                road,
                bool(low <= composite <= high),
                f"composite {composite:.4f}; bands {low:.4f} .. {high:.4f}",
            )
        )
    return rows


def check_claims(tables: Mapping[str, pd.DataFrame | None]) -> pd.DataFrame:
    """Check the paper's claims (``docs/reproduction.md``) on a run's tables.

    Args:
        tables: ``"primitives"``, ``"composition"`` and ``"assessment"`` (the tidy
            tables of ``docs/interface.md``); a missing one skips its claims.

    Returns:
        One row per claim and place: ``figure``, ``claim``, ``where``, ``held``, ``measured``.
    """
    rows: list[tuple] = []
    if tables.get("primitives") is not None:
        rows += _figure3(tables["primitives"])
    composition = tables.get("composition")
    if composition is not None:
        roads = set(composition["road"])
        if "fig4" in roads:
            rows += _rises(composition, "fig4", "4")
            rows += _similar(_final_weights(composition, "fig4"), [(0, 2)], (0, 1), "fig4", "4")
        if "fig5" in roads:
            weights = _final_weights(composition, "fig5")
            rows += _rises(composition, "fig5", "5")
            rows += _similar(weights, [(0, 2), (1, 3)], (0, 1), "fig5", "5")
            rows += _swings(weights)
    if tables.get("assessment") is not None:
        rows += _figure7(tables["assessment"])
        rows += _figure8(tables["assessment"])
    return pd.DataFrame(rows, columns=list(CLAIM_COLUMNS))
