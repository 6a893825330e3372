"""The paper's claims judged by stated tests (analysis.reports.claims), on tables built to
hold, to fail, or to be too noisy to say."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import scenarios
from analysis.reports.claims import (
    ALPHA,
    CLAIM_COLUMNS,
    JUDGED_COLUMNS,
    STATEMENTS,
    VERDICTS,
    check_claims,
    judge_claims,
    verdict_counts,
)

DOCS = Path(__file__).resolve().parents[2] / "docs" / "reproduction.md"
BASIS = list(scenarios.BASIS)


# -- tables ---------------------------------------------------------------------------------------


def primitives_table(apprentice, expert, collisions=(0.01, 0.01)) -> pd.DataFrame:
    """R3's lane use of the apprentice and the expert, and their collisions per step."""
    return pd.DataFrame(
        [
            ("R3", driver, lane, float(use[lane]), rate)
            for driver, use, rate in (
                ("apprentice", apprentice, collisions[0]),
                ("expert", expert, collisions[1]),
            )
            for lane in range(5)
        ],
        columns=["primitive", "driver", "lane", "lane_use", "collisions_per_step"],
    )


def composition_table(values: dict, weights: dict) -> pd.DataFrame:
    """Per road: ``values[road]`` the game value, (regions, iterations); ``weights[road]`` the
    mixtures, (regions, primitives), the same at every iteration."""
    rows = []
    for road, value in values.items():
        for region, series in enumerate(np.asarray(value)):
            for iteration, v in enumerate(series, start=1):
                for name, w in zip(BASIS, weights[road][region], strict=True):
                    rows.append((road, region, iteration, name, float(w), float(v)))
    return pd.DataFrame(
        rows, columns=["road", "region", "iteration", "primitive", "weight", "game_value"]
    )


def composites_table(weights: dict) -> pd.DataFrame:
    """Per road: ``weights[road]`` the weights the composite plays, (regions, primitives)."""
    rows = [
        (road, region, name, float(w))
        for road, mixtures in weights.items()
        for region, mixture in enumerate(mixtures)
        for name, w in zip(BASIS, mixture, strict=True)
    ]
    return pd.DataFrame(rows, columns=["road", "region", "primitive", "weight"])


def composed(values: dict, weights: dict, logged: dict | None = None) -> dict:
    """A run's composition: its log (``logged`` its weights, else ``weights``) and the weights
    its composite plays, ``weights``."""
    return {
        "composition": composition_table(values, logged or weights),
        "composites": composites_table(weights),
    }


def assessment_table(deviations: dict, collisions: dict | None = None) -> pd.DataFrame:
    """``deviations[road][policy]`` (and ``collisions``): one value per assessment game."""
    rows = []
    for road, policies in deviations.items():
        for policy, games in policies.items():
            hits = (collisions or {}).get(road, {}).get(policy, np.full(len(games), 0.01))
            for seed, (d, c) in enumerate(zip(games, hits, strict=True)):
                rows.append((road, policy, seed, 100, float(d), float(c)))
    return pd.DataFrame(
        rows,
        columns=["road", "policy", "seed", "steps", "deviations_per_step", "collisions_per_step"],
    )


def only(frame: pd.DataFrame, key: str) -> pd.DataFrame:
    return frame[frame["claim"] == STATEMENTS[key]]


def noise(rng, shape, scale=0.01):
    return rng.normal(0.0, scale, size=shape)


# -- the columns ----------------------------------------------------------------------------------


def test_check_claims_keeps_its_columns_and_adds_the_verdicts(rng):
    games = {road: {p: 0.2 + noise(rng, 5) for p in [*BASIS, "composite"]} for road in "aj"}
    claims = check_claims({"assessment": assessment_table(games)})
    assert tuple(claims.columns) == CLAIM_COLUMNS
    assert list(claims.columns[:5]) == ["figure", "claim", "where", "held", "measured"]
    assert set(claims["verdict"]) <= set(VERDICTS)
    assert (claims["held"] == (claims["verdict"] == "holds")).all()
    assert set(claims["replicates"]) == {5}


def test_judge_claims_has_the_columns_of_claims_parquet(rng):
    runs = [
        {
            "primitives": primitives_table(
                [0.05, 0.4, 0.1, 0.4, 0.05], [0.05, 0.42, 0.06, 0.42, 0.05]
            ),
            **composed({"fig4": 0.5 + noise(rng, (3, 20))}, {"fig4": rng.dirichlet(np.ones(8), 3)}),
        }
        for _ in range(3)
    ]
    judged = judge_claims(runs)
    assert tuple(judged.columns) == JUDGED_COLUMNS
    assert set(judged["seeds"]) == {3}
    assert judged["seeds"].dtype == "int64"
    assert judged.loc[judged["figure"] == "4", "region"].tolist() == ["0", "1", "2", "0 and 2"]
    assert judged.loc[judged["figure"] == "3", "region"].isna().all()
    # one row per claim and place
    assert not judged.duplicated(["figure", "claim", "road", "region"]).any()


# -- figure 7: the composite against the primitives ------------------------------------------------


def test_the_composite_below_the_average_holds_fails_or_is_undecided(rng):
    primitives = {p: 0.3 + noise(rng, 6) for p in BASIS}
    verdicts = {}
    for name, composite in (
        ("best", 0.1 + noise(rng, 6)),
        ("worst", 0.5 + noise(rng, 6)),
        ("as good", 0.3 + noise(rng, 6, 0.05)),
    ):
        table = assessment_table({"a": {**primitives, "composite": composite}})
        row = only(check_claims({"assessment": table}), "below average").iloc[0]
        verdicts[name] = row["verdict"]
        assert row["ci_low"] <= row["estimate"] <= row["ci_high"]
    assert verdicts == {"best": "holds", "worst": "fails", "as good": "undecided"}


def test_a_noisy_difference_of_means_is_not_a_verdict(rng):
    """The defect: a bare comparison of noisy means (the composite's mean 0.001 below the
    primitives' average, with a spread 30 times that) called the claim held."""
    primitives = {p: np.full(4, 0.3) for p in BASIS}
    composite = 0.299 + np.array([0.03, -0.03, 0.03, -0.03])
    row = only(
        check_claims(
            {"assessment": assessment_table({"a": {**primitives, "composite": composite}})}
        ),
        "below average",
    ).iloc[0]
    assert row["estimate"] > 0 and row["verdict"] == "undecided" and not row["held"]


def test_on_the_long_roads_the_composite_must_beat_every_primitive(rng):
    """j and k have six and nine regions (long); a has two. One primitive as good as the
    composite leaves the claim undecided; one better makes it fail."""
    base = {p: 0.4 + noise(rng, 8) for p in BASIS}
    composite = 0.2 + noise(rng, 8)
    ties = {**base, "R5": composite + noise(rng, 8, 0.02)}
    better = {**base, "R5": composite - 0.1}
    table = assessment_table(
        {
            "a": {**base, "composite": composite},
            "j": {**base, "composite": composite},
            "k": {**ties, "composite": composite},
            "gen-4-6": {**better, "composite": composite},
        }
    )
    claims = only(check_claims({"assessment": table}), "best").set_index("where")
    assert claims["verdict"].to_dict() == {"j": "holds", "k": "undecided", "gen-4-6": "fails"}
    # the row reports the part that decides: R5 against the composite
    assert claims.loc["gen-4-6", "estimate"] == pytest.approx(-0.1)
    assert "best primitive R5" in claims.loc["gen-4-6", "measured"]


def test_a_composite_of_the_other_mode_is_no_primitive(rng):
    """The assessment drives the composite of the other mode beside the run's; counted among
    the primitives, its low deviations would pull their average down and beat the composite
    on the long roads."""
    games = {p: 0.4 + noise(rng, 6) for p in BASIS}
    games |= {"composite": 0.2 + noise(rng, 6), "composite (mixture)": 0.1 + noise(rng, 6)}
    claims = check_claims({"assessment": assessment_table({"k": games})}).set_index("claim")
    assert claims.loc[STATEMENTS["best"], "verdict"] == "holds"
    assert "best primitive R" in claims.loc[STATEMENTS["best"], "measured"]
    assert "primitives' average 0.4" in claims.loc[STATEMENTS["below average"], "measured"]


def test_generated_roads_are_judged_by_figure_7_only(rng):
    policies = [*BASIS, "composite"]
    games = {"gen-1-3": {p: 0.2 + noise(rng, 4) for p in policies}}
    claims = check_claims({"generated": assessment_table(games)})
    assert set(claims["figure"]) == {"7"} and set(claims["where"]) == {"gen-1-3"}
    both = check_claims(
        {
            "assessment": assessment_table({"b": games["gen-1-3"]}),
            "generated": assessment_table(games),
        }
    )
    assert set(both.loc[both["figure"] == "8", "where"]) == {"b"}


# -- figure 8: the bands --------------------------------------------------------------------------


def _bands_table(rng, composite, games=10, spread=0.0005):
    collisions = {p: 0.010 + noise(rng, games, spread) for p in scenarios.BROAD}
    collisions |= {p: 0.020 + noise(rng, games, spread) for p in scenarios.NARROW}
    collisions["composite"] = composite + noise(rng, games, spread)
    deviations = {p: np.full(games, 0.2) for p in collisions}
    return assessment_table({"c": deviations}, {"c": collisions})


@pytest.mark.parametrize(
    ("composite", "verdict"),
    [(0.015, "holds"), (0.0101, "undecided"), (0.025, "fails"), (0.005, "fails")],
)
def test_between_the_bands_is_decided_on_intervals(rng, composite, verdict):
    """The defect: 'between' was a comparison of means. A composite whose mean is inside the
    bands but within noise of the broad one (0.0101 against 0.0100) is undecided now."""
    claims = check_claims({"assessment": _bands_table(rng, composite)})
    assert only(claims, "between").iloc[0]["verdict"] == verdict
    assert only(claims, "bands").iloc[0]["verdict"] == "holds"


# -- figures 4 and 5 ------------------------------------------------------------------------------


def _rising(rng, rise, iterations=200, spread=0.02):
    trend = np.linspace(0.0, rise, iterations)
    return 0.7 + trend + noise(rng, iterations, spread)


def test_the_game_value_rises_falls_or_is_flat(rng):
    values = np.stack([_rising(rng, 0.05), _rising(rng, -0.05), _rising(rng, 0.0)])
    table = composition_table({"fig4": values}, {"fig4": np.full((3, 8), 1 / 8)})
    claims = only(check_claims({"composition": table}), "rises")
    assert claims["where"].tolist() == [f"fig4 region {r}" for r in range(3)]
    assert claims["verdict"].tolist() == ["holds", "fails", "undecided"]
    assert set(claims["replicates"]) == {20}  # a tenth of 200 iterations, paired


def test_over_seeds_a_flat_game_value_does_not_rise(rng):
    """The defect: "last tenth above the first" on means held in about half the flat regions
    (noise); over ten seeds with a stated test, none of the four does."""
    runs = []
    for _ in range(10):
        values = np.stack([_rising(rng, 0.0) for _ in range(4)])
        runs.append(
            {"composition": composition_table({"fig5": values}, {"fig5": np.full((4, 8), 1 / 8)})}
        )
    rises = only(judge_claims(runs), "rises")
    assert len(rises) == 4 and set(rises["seeds"]) == {10}
    assert set(rises["verdict"]) == {"undecided"}
    single = [only(check_claims(run), "rises") for run in runs]
    bare = sum(
        float(re.search(r"last tenth ([-0-9.]+)", m)[1])
        > float(re.search(r"first tenth ([-0-9.]+)", m)[1])
        for frame in single
        for m in frame["measured"]
    )
    assert 5 <= bare <= 35  # the bare comparison "held" in many of these 40 flat regions


def _mixtures(rng, shapes, spread, seeds=8):
    """fig5's final mixtures in ``seeds`` runs: each shape's own mixture plus noise."""
    runs = []
    for _ in range(seeds):
        weights = np.stack([shapes[k % 2] + rng.normal(0, spread, 8) for k in range(4)])
        weights = np.clip(weights, 0, None)
        weights /= weights.sum(axis=1, keepdims=True)
        values = 0.7 + noise(rng, (4, 10))
        runs.append(composed({"fig5": values}, {"fig5": weights}))
    return runs


def test_similar_mixtures_must_differ_from_other_shapes(rng):
    """The defect: 'similar' asked only that same-shape regions be within 0.1 of each other,
    so identical mixtures everywhere (nothing told apart) held. Now the same-shape pairs
    must be nearer than the pairs of different shapes."""
    left = np.array([0.3, 0.02, 0.02, 0.3, 0.02, 0.02, 0.3, 0.02])
    right = left[::-1]
    told_apart = only(judge_claims(_mixtures(rng, (left, right), 0.01)), "similar")
    assert told_apart["region"].tolist() == ["0 and 2", "1 and 3"]
    assert set(told_apart["verdict"]) == {"holds"}
    same = only(judge_claims(_mixtures(rng, (left, left), 0.0)), "similar")
    assert set(same["verdict"]) == {"undecided"} and (same["estimate"] == 0).all()
    # one run measures each distance once: nothing is decided on one run
    assert set(
        only(check_claims(_mixtures(rng, (left, right), 0.01, 1)[0]), "similar")["verdict"]
    ) == {"undecided"}


def test_mixtures_nearer_across_shapes_fail(rng):
    """Regions 0 and 2 of fig5 drawn alike with 1 and 3 (the pattern of shapes broken)."""
    left = np.array([0.3, 0.02, 0.02, 0.3, 0.02, 0.02, 0.3, 0.02])
    runs = []
    for _ in range(8):
        a, b = (left + rng.normal(0, 0.01, 8) for _ in range(2))
        weights = np.clip(np.stack([a, a, b, b]), 0, None)  # 0 = 1, 2 = 3
        weights /= weights.sum(axis=1, keepdims=True)
        runs.append(composed({"fig5": 0.7 + noise(rng, (4, 10))}, {"fig5": weights}))
    similar = only(judge_claims(runs), "similar")
    assert set(similar["verdict"]) == {"fails"}


def test_the_swings_lean_the_way_their_region_swings(rng):
    toward_left = np.array([0.05, 0.05, 0.05, 0.3, 0.05, 0.05, 0.4, 0.05])  # R4, R7
    toward_right = np.array([0.05, 0.05, 0.05, 0.05, 0.3, 0.05, 0.05, 0.4])  # R5, R8
    holds = only(judge_claims(_mixtures(rng, (toward_left, toward_right), 0.01)), "swing MEANDER_L")
    assert holds["region"].tolist() == ["0", "2"] and set(holds["verdict"]) == {"holds"}
    wrong = judge_claims(_mixtures(rng, (toward_right, toward_left), 0.01))
    assert set(only(wrong, "swing MEANDER_R")["verdict"]) == {"fails"}


def test_the_mixtures_judged_are_the_composites_not_the_logs_last_iteration(rng):
    """The defect: "similar mixtures" and the swings judged the log's last iteration w(T), not
    the weights the composite plays (w(T+1), or the time average when nature learns). Here
    the log's last iteration leans the other way everywhere: the verdicts follow the
    composites; without them those claims are left out, and "rises" is judged on the log."""
    toward_left = np.array([0.05, 0.05, 0.05, 0.3, 0.05, 0.05, 0.4, 0.05])  # R4, R7
    toward_right = toward_left[::-1]
    runs = []
    for _ in range(8):
        played = np.stack([toward_left, toward_right] * 2) + rng.normal(0, 0.005, (4, 8))
        played /= played.sum(axis=1, keepdims=True)
        runs.append(
            composed(
                {"fig5": 0.7 + noise(rng, (4, 10))},
                {"fig5": played},
                logged={"fig5": np.stack([toward_right, toward_right, toward_left, toward_left])},
            )
        )
    judged = judge_claims(runs)
    for key in ("swing MEANDER_L", "swing MEANDER_R", "similar"):
        assert set(only(judged, key)["verdict"]) == {"holds"}, key
    without = judge_claims([{"composition": run["composition"]} for run in runs])
    assert set(without["claim"]) == {STATEMENTS["rises"]}
    assert only(without, "rises")["region"].tolist() == ["0", "1", "2", "3"]


# -- figure 3 -------------------------------------------------------------------------------------


def test_figure_3_over_seeds(rng):
    expert = np.array([0.04, 0.42, 0.08, 0.42, 0.04])
    runs = []
    for _ in range(6):
        apprentice = np.clip(expert + rng.normal(0, 0.01, 5), 0, None)
        apprentice /= apprentice.sum()
        collisions = (0.012 + rng.normal(0, 0.0002), 0.010 + rng.normal(0, 0.0002))
        runs.append({"primitives": primitives_table(apprentice, expert, collisions)})
    judged = judge_claims(runs).set_index("claim")["verdict"]
    assert judged[STATEMENTS["lanes"]] == "holds"
    assert judged[STATEMENTS["close"]] == "holds"
    assert judged[STATEMENTS["collisions"]] == "holds"
    # an apprentice that uses every lane alike is not close: it is the reference itself
    uniform = [{"primitives": primitives_table(np.full(5, 0.2), expert)} for _ in range(3)]
    judged = judge_claims(uniform).set_index("claim")
    assert judged.loc[STATEMENTS["close"], "verdict"] == "undecided"
    assert judged.loc[STATEMENTS["lanes"], "verdict"] == "fails"  # 40% in lanes 1 and 3
    # one run: figure 3 is measured once, so nothing is decided
    assert set(check_claims(runs[0])["verdict"]) == {"undecided"}


# -- the docs -------------------------------------------------------------------------------------


def test_the_docs_state_every_claim_and_its_test_before_the_table():
    text = DOCS.read_text(encoding="utf-8")
    table = text.index("| figure | claim |")
    for statement in STATEMENTS.values():
        assert statement in text[:table], statement
    assert f"alpha = {ALPHA}" in text[:table]


def test_verdict_counts_count_every_place(rng):
    games = {road: {p: 0.2 + noise(rng, 5) for p in [*BASIS, "composite"]} for road in "abj"}
    claims = check_claims({"assessment": assessment_table(games)})
    counts = verdict_counts(claims)
    assert list(counts.columns) == ["figure", "claim", *VERDICTS]
    assert counts[list(VERDICTS)].to_numpy().sum() == len(claims)
