"""The paper's claims, judged by tests stated in advance: on one run, and over many seeds.

Each claim of Rosman & Ramamoorthy's section III that ``docs/reproduction.md`` states is
turned into a **statistic** measured on a run's tidy tables (those of ``nature-game
reproduce``), oriented so that the claim says it is above 0, and a **test** of it at level
:data:`ALPHA` (one-sided): Student's one-sample t test (:func:`analysis.stats.one_sided_t_test`)
with its ``1 - ALPHA`` confidence bounds. The verdict is ``holds`` when the test decides for
the claim (the lower bound is above 0), ``fails`` when the opposite one-sided test decides
against it (the upper bound is below 0), and ``undecided`` otherwise (too few replicates, too
much noise). A claim made of several parts (the composite lies above one band *and* below
the other; it beats *every* primitive) holds when every part holds (an intersection-union
test, of level ``ALPHA`` as it is) and fails when one part fails at ``ALPHA / parts``
(Bonferroni); its estimate, bounds and p-value are those of the part that decides (the one
with the largest p-value, or the failing one).

The replicates are of two kinds:

* :func:`check_claims` judges one run, replicated by its own games where it has any: the
  assessment's games (one per assessment seed) and the composition's iterations; a claim the
  run measures once (figure 3's lane use and collisions, the mixtures of figures 4 and 5) is
  ``undecided`` there;
* :func:`judge_claims` judges many runs (one per master seed, ``nature-game claims``), the
  runs being the replicates: each run's statistic is the mean of its own replicates, and the
  test is over the runs. This is the judgement ``docs/reproduction.md`` reports.

The statistics, per place (the docs state them before the table, in the same words):

* figure 3, R3's primitive: the share of its steps in lanes 1 and 3, less one half ("the
  vast majority"); the total variation from the expert's lane use of a driver that uses every
  lane alike, less the apprentice's ("a very similar distribution", measured against a
  reference that knows nothing of the road); its collisions per step less the expert's;
* figures 4 and 5, per region: the mean game value over the last tenth of the iterations less
  the first tenth's (iteration ``i`` of the one paired with iteration ``i`` of the other;
  Algorithm 2's log, ``composition.parquet``);
  per pair of regions of the same shape (the same template, :func:`scenarios.composition`):
  the mean total variation between the composite's mixtures of the road's pairs of regions
  of different shapes, less this pair's; on ``fig5``, per region, the composite's weight on
  the primitives that swing as the region does less its weight on those that swing the other
  way (``R4`` and ``R7`` swing left, like ``MEANDER_L``; ``R5`` and ``R8`` right, like
  ``MEANDER_R``). The composite's mixtures are the weights it plays (``composites.parquet``:
  ``w(T+1)`` against a fixed nature, the time average when nature learns), not the log's
  last iteration;
* figure 7, per road: the primitives' average deviations per step less the composite's (the
  ``composite`` policy; another composite driven beside it, ``composite (MODE)``, is neither
  judged nor counted among the primitives); on
  the long roads (:data:`LONG_REGIONS` regions or more: ``j`` and ``k``), for each
  primitive, its deviations less the composite's (all must hold);
* figure 8, per road: the narrow primitives' average collisions per step less the broad
  ones' (``scenarios.BROAD``, ``scenarios.NARROW``); the composite's less the broad band's,
  and the narrow band's less the composite's (both must hold).

A claim the tables cannot speak to (a road with fewer regions, a library without the
primitives a claim is about, an assessment without the composite, a run without the
composite's weights) is left out, not guessed.
Nothing here is tuned: no threshold is set from the results.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

import scenarios
from analysis.stats import TTest, one_sided_t_test
from nature_game.base.errors import NatureGameError

__all__ = [
    "ALPHA",
    "CLAIM_COLUMNS",
    "JUDGED_COLUMNS",
    "LONG_REGIONS",
    "STATEMENTS",
    "VERDICTS",
    "check_claims",
    "judge_claims",
    "verdict_counts",
]

#: The level of every claim's one-sided test.
ALPHA = 0.05
#: A claim's verdicts.
VERDICTS = ("holds", "fails", "undecided")
#: The columns of :func:`check_claims`' frame (one run).
CLAIM_COLUMNS = (
    "figure",
    "claim",
    "where",
    "held",
    "measured",
    "verdict",
    "estimate",
    "ci_low",
    "ci_high",
    "p_value",
    "replicates",
)
#: The columns of :func:`judge_claims`' frame (many runs: ``claims.parquet``).
JUDGED_COLUMNS = (
    "figure",
    "claim",
    "road",
    "region",
    "seeds",
    "estimate",
    "ci_low",
    "ci_high",
    "p_value",
    "verdict",
)
#: A road is long (figure 7's "as the roads lengthen") with this many regions or more: the
#: assessment roads ``j`` (6) and ``k`` (9).
LONG_REGIONS = 6

_LEFT, _RIGHT = ("R4", "R7"), ("R5", "R8")
#: The composite judged; every policy named so, or ``composite (MODE)`` (the composite of the
#: other mode, driven beside it), is no primitive.
_COMPOSITE = "composite"
_SWINGS = {"MEANDER_L": (_LEFT, _RIGHT), "MEANDER_R": (_RIGHT, _LEFT)}

#: Every claim's statement, by key, as the ``claim`` column gives it.
STATEMENTS = {
    "lanes": "the R3 primitive uses lanes 1 and 3 for most of its steps (more than half)",
    "close": "its lane use is close to the expert's (nearer than a uniform lane use)",
    "collisions": "it has somewhat more collisions than the expert",
    "rises": "the game value rises over the iterations (last tenth above the first)",
    "similar": "regions of the same shape get similar mixtures (nearer than regions of "
    "different shapes)",
    "swing MEANDER_L": "a left-swinging (MEANDER_L) region leans on the left-swinging R4, R7 "
    "more than on R5, R8",
    "swing MEANDER_R": "a right-swinging (MEANDER_R) region leans on the right-swinging R5, R8 "
    "more than on R4, R7",
    "below average": "the composite deviates less than the average of the eight primitives",
    "best": "on the long roads the composite deviates less than every primitive",
    "bands": "the broad primitives collide less than the narrow ones",
    "between": "the composite lies between the two bands",
}


@dataclass(frozen=True)
class _Evidence:
    """What one run measured of a claim at one place.

    ``parts`` maps each part of the claim to its replicates in the run (games, or pairs of
    iterations; a single value when the run measures it once), oriented so that the claim
    says their mean is above 0.
    """

    figure: str
    key: str
    road: str
    regions: tuple[int, ...]
    parts: Mapping[str, np.ndarray]
    measured: str

    @property
    def place(self) -> tuple[str, str, str, tuple[int, ...]]:
        return (self.figure, self.key, self.road, self.regions)


def _region_label(regions: tuple[int, ...]) -> str | None:
    return " and ".join(str(r) for r in regions) if regions else None


def _where(road: str, regions: tuple[int, ...]) -> str:
    if not regions:
        return road
    return f"{road} region{'s' if len(regions) > 1 else ''} {_region_label(regions)}"


def _tv(p: np.ndarray, q: np.ndarray) -> float:
    return float(0.5 * np.abs(np.asarray(p) - np.asarray(q)).sum())


def _one(value: float) -> dict[str, np.ndarray]:
    return {"": np.array([value])}


# -- what one run measures ------------------------------------------------------------------


def _figure3(primitives: pd.DataFrame) -> list[_Evidence]:
    r3 = primitives[primitives["primitive"] == "R3"]
    if r3.empty or set(r3["driver"]) != {"apprentice", "expert"}:
        return []
    use = r3.pivot(index="driver", columns="lane", values="lane_use")
    apprentice, expert = use.loc["apprentice"].to_numpy(), use.loc["expert"].to_numpy()
    share = float(apprentice[1] + apprentice[3])
    distance = _tv(apprentice, expert)
    reference = _tv(np.full(len(expert), 1.0 / len(expert)), expert)
    collisions = r3.groupby("driver")["collisions_per_step"].first()
    more = float(collisions["apprentice"] - collisions["expert"])
    return [
        _Evidence("3", "lanes", "R3", (), _one(share - 0.5), f"lanes 1 and 3: {share:.1%}"),
        _Evidence(
            "3",
            "close",
            "R3",
            (),
            _one(reference - distance),
            f"total variation {distance:.3f} from the expert's (uniform lane use: {reference:.3f})",
        ),
        _Evidence(
            "3",
            "collisions",
            "R3",
            (),
            _one(more),
            f"apprentice {collisions['apprentice']:.4f}, expert {collisions['expert']:.4f} "
            "per step",
        ),
    ]


def _rises(composition: pd.DataFrame, road: str, figure: str) -> list[_Evidence]:
    frame = composition[composition["road"] == road]
    values = frame.groupby(["region", "iteration"])["game_value"].first().unstack(0)
    tenth = max(1, len(values) // 10)
    evidence = []
    for region in values.columns:
        series = values[region].dropna().to_numpy()
        first, last = series[:tenth], series[-tenth:]
        evidence.append(
            _Evidence(
                figure,
                "rises",
                road,
                (int(region),),
                {"": last - first},
                f"first tenth {first.mean():.4f}, last tenth {last.mean():.4f}",
            )
        )
    return evidence


def _composite_weights(composites: pd.DataFrame, road: str) -> pd.DataFrame:
    """The weights the composite plays on ``road`` (``composites.parquet``): region x primitive."""
    frame = composites[composites["road"] == road]
    return frame.pivot(index="region", columns="primitive", values="weight")


def _shapes(road: str) -> tuple[str, ...]:
    """The templates of a built-in or generated road's regions; () for another road."""
    try:
        return scenarios.composition(road)
    except NatureGameError:
        return ()


def _similar(weights: pd.DataFrame, road: str, figure: str) -> list[_Evidence]:
    shapes = _shapes(road)
    present = [r for r in range(len(shapes)) if r in weights.index]
    pairs = list(combinations(present, 2))
    same = [(a, b) for a, b in pairs if shapes[a] == shapes[b]]
    different = [(a, b) for a, b in pairs if shapes[a] != shapes[b]]
    if not different:
        return []
    contrast = float(np.mean([_tv(weights.loc[a], weights.loc[b]) for a, b in different]))
    evidence = []
    for a, b in same:
        distance = _tv(weights.loc[a], weights.loc[b])
        evidence.append(
            _Evidence(
                figure,
                "similar",
                road,
                (a, b),
                _one(contrast - distance),
                f"total variation {distance:.3f} (between regions of different shapes: "
                f"{contrast:.3f} on average)",
            )
        )
    return evidence


def _swings(weights: pd.DataFrame, road: str) -> list[_Evidence]:
    if not set(_LEFT + _RIGHT) <= set(weights.columns):
        return []
    evidence = []
    for region, shape in enumerate(_shapes(road)):
        if shape not in _SWINGS or region not in weights.index:
            continue
        toward, away = _SWINGS[shape]
        lean = float(weights.loc[region, list(toward)].sum())
        other = float(weights.loc[region, list(away)].sum())
        evidence.append(
            _Evidence(
                "5",
                f"swing {shape}",
                road,
                (region,),
                _one(lean - other),
                f"weight on {', '.join(toward)} {lean:.3f}, on {', '.join(away)} {other:.3f}",
            )
        )
    return evidence


def _games(assessment: pd.DataFrame, column: str) -> dict[str, pd.DataFrame]:
    """Each road's games: one row per assessment seed, one column per policy."""
    table = assessment.groupby(["road", "seed", "policy"], sort=False)[column].mean().unstack()
    return {str(road): frame.droplevel(0) for road, frame in table.groupby(level=0, sort=False)}


def _long(road: str) -> bool:
    try:
        return scenarios.get(road).n_regions >= LONG_REGIONS
    except NatureGameError:
        return False


def _figure7(assessment: pd.DataFrame) -> list[_Evidence]:
    evidence = []
    for road, games in _games(assessment, "deviations_per_step").items():
        primitives = [c for c in games.columns if not str(c).startswith(_COMPOSITE)]
        if _COMPOSITE not in games.columns or not primitives:
            continue
        composite = games["composite"].to_numpy()
        average = games[primitives].mean(axis=1).to_numpy()
        evidence.append(
            _Evidence(
                "7",
                "below average",
                road,
                (),
                {"": average - composite},
                f"composite {composite.mean():.3f}, primitives' average {average.mean():.3f} "
                "per step",
            )
        )
        if _long(road):
            means = games[primitives].mean()
            best = str(means.idxmin())
            evidence.append(
                _Evidence(
                    "7",
                    "best",
                    road,
                    (),
                    {p: games[p].to_numpy() - composite for p in primitives},
                    f"composite {composite.mean():.3f}, best primitive {best} "
                    f"{means[best]:.3f} per step",
                )
            )
    return evidence


def _figure8(assessment: pd.DataFrame) -> list[_Evidence]:
    evidence = []
    for road, games in _games(assessment, "collisions_per_step").items():
        if not {"composite", *scenarios.BROAD, *scenarios.NARROW} <= set(games.columns):
            continue
        broad = games[list(scenarios.BROAD)].mean(axis=1).to_numpy()
        narrow = games[list(scenarios.NARROW)].mean(axis=1).to_numpy()
        composite = games["composite"].to_numpy()
        evidence.append(
            _Evidence(
                "8",
                "bands",
                road,
                (),
                {"": narrow - broad},
                f"broad {broad.mean():.4f}, narrow {narrow.mean():.4f} per step",
            )
        )
        evidence.append(
            _Evidence(
                "8",
                "between",
                road,
                (),
                {
                    "above the broad band": composite - broad,
                    "below the narrow band": narrow - composite,
                },
                f"composite {composite.mean():.4f}; bands {broad.mean():.4f} (broad) .. "
                f"{narrow.mean():.4f} (narrow)",
            )
        )
    return evidence


def _evidence(tables: Mapping[str, pd.DataFrame | None]) -> list[_Evidence]:
    """Everything one run's tables measure of the claims, in the docs' order."""
    found: list[_Evidence] = []
    if tables.get("primitives") is not None:
        found += _figure3(tables["primitives"])
    composition, composites = tables.get("composition"), tables.get("composites")
    logged = set() if composition is None else set(composition["road"])
    played = set() if composites is None else set(composites["road"])
    for road, figure in (("fig4", "4"), ("fig5", "5")):
        if road in logged:
            found += _rises(composition, road, figure)
        if road in played:
            weights = _composite_weights(composites, road)
            found += _similar(weights, road, figure)
            if road == "fig5":
                found += _swings(weights, road)
    assessment = tables.get("assessment")
    generated = tables.get("generated")
    figure7 = [frame for frame in (assessment, generated) if frame is not None]
    if figure7:
        found += _figure7(pd.concat(figure7, ignore_index=True))
    if assessment is not None:
        found += _figure8(assessment)
    return found


# -- deciding -------------------------------------------------------------------------------


def _p(value: float) -> float:
    return 2.0 if math.isnan(value) else value


def _decide(tests: Sequence[TTest], alpha: float) -> tuple[TTest, str]:
    """The verdict of a claim whose parts were tested by ``tests``, and the part that decides.

    Fails when a part's opposite test decides at ``alpha / len(tests)``; holds when every
    part's test decides at ``alpha``; else undecided (see the module docstring).
    """
    failing = min(tests, key=lambda test: _p(test.p_below))
    if failing.p_below <= alpha / len(tests):
        return failing, "fails"
    deciding = max(tests, key=lambda test: _p(test.p_above))
    if all(test.p_above <= alpha for test in tests):
        return deciding, "holds"
    return deciding, "undecided"


def check_claims(
    tables: Mapping[str, pd.DataFrame | None], *, alpha: float = ALPHA
) -> pd.DataFrame:
    """Judge the paper's claims (``docs/reproduction.md``) on one run's tables.

    Each claim at each place is tested on the run's own replicates (the assessment's games,
    the composition's iterations; see the module docstring); what the run measures once is
    ``undecided`` (:func:`judge_claims` decides it over seeds).

    Args:
        tables: ``"primitives"``, ``"composition"``, ``"composites"`` and ``"assessment"``
            (the tidy tables of ``docs/interface.md`` and ``composites.parquet``, the weights
            the composite plays, which "similar mixtures" and the swings judge), and
            ``"generated"`` (an assessment of more roads, judged by figure 7's claims); a
            missing one skips its claims.
        alpha: the level of each one-sided test.

    Returns:
        One row per claim and place (:data:`CLAIM_COLUMNS`): ``figure``, ``claim`` (its
        statement), ``where``, ``held`` (``verdict == "holds"``), ``measured`` (the run's
        values, in words), ``verdict`` (:data:`VERDICTS`), ``estimate`` (the statistic),
        ``ci_low`` and ``ci_high`` (its ``1 - alpha`` one-sided bounds), ``p_value`` (the
        one-sided p-value of the test for the claim) and ``replicates``.
    """
    rows = []
    for found in _evidence(tables):
        test, verdict = _decide(
            [one_sided_t_test(values, alpha) for values in found.parts.values()], alpha
        )
        rows.append(
            (
                found.figure,
                STATEMENTS[found.key],
                _where(found.road, found.regions),
                verdict == "holds",
                found.measured,
                verdict,
                test.estimate,
                test.ci_low,
                test.ci_high,
                test.p_above,
                test.n,
            )
        )
    return pd.DataFrame(rows, columns=list(CLAIM_COLUMNS))


def judge_claims(
    runs: Iterable[Mapping[str, pd.DataFrame | None]], *, alpha: float = ALPHA
) -> pd.DataFrame:
    """Judge the paper's claims over many runs, each run one replicate (``claims.parquet``).

    Each run's statistic at each place is the mean of its own replicates (the means of
    :func:`check_claims`' statistics); the claim's test is over the runs that measured it.

    Args:
        runs: each run's tables, as :func:`check_claims` takes them (one run per master seed).
        alpha: the level of each one-sided test.

    Returns:
        One row per claim and place (:data:`JUDGED_COLUMNS`): ``figure``, ``claim`` (its
        statement), ``road``, ``region`` (``"2"``, ``"0 and 2"`` for a pair, none for a
        whole road), ``seeds`` (the runs that measured it), ``estimate`` (the mean of the
        runs' statistics), ``ci_low`` and ``ci_high`` (its ``1 - alpha`` one-sided bounds),
        ``p_value`` (the one-sided p-value of the test for the claim) and ``verdict``.
    """
    statistics: dict[tuple, dict[str, list[float]]] = {}
    for tables in runs:
        for found in _evidence(tables):
            parts = statistics.setdefault(found.place, {})
            for part, values in found.parts.items():
                parts.setdefault(part, []).append(float(np.mean(values)))
    rows = []
    for (figure, key, road, regions), parts in statistics.items():
        test, verdict = _decide([one_sided_t_test(v, alpha) for v in parts.values()], alpha)
        rows.append(
            (
                figure,
                STATEMENTS[key],
                road,
                _region_label(regions),
                min(len(v) for v in parts.values()),
                test.estimate,
                test.ci_low,
                test.ci_high,
                test.p_above,
                verdict,
            )
        )
    frame = pd.DataFrame(rows, columns=list(JUDGED_COLUMNS))
    frame["region"] = frame["region"].astype("string")
    frame["seeds"] = frame["seeds"].astype("int64")
    return frame


def verdict_counts(claims: pd.DataFrame, by: Sequence[str] = ("figure", "claim")) -> pd.DataFrame:
    """How many places each claim holds, fails or is undecided in.

    Args:
        claims: :func:`check_claims`' or :func:`judge_claims`' frame.
        by: the columns to count within (the figure and the claim, by default).

    Returns:
        One row per value of ``by``, in their order: the ``by`` columns and a count per
        verdict (:data:`VERDICTS`).
    """
    counts = (
        claims.groupby(list(by), sort=False)["verdict"]
        .value_counts()
        .unstack(fill_value=0)
        .reindex(columns=list(VERDICTS), fill_value=0)
        .reset_index()
    )
    counts.columns.name = None
    return counts
