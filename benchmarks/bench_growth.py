"""How the cost of composition and assessment grows with the road, the primitives and the horizon.

Run: ``python benchmarks/bench_growth.py [--iterations T] [--out FILE.png] [--table FILE.csv]``
(``--replot`` redraws the plot from the table of an earlier run)

Three sweeps, each varying one size and holding the others at the full run's values (road
length 25 rows, 8 primitives, horizon 5):

* road length ``L``: 5, 10, 25, 50, 100, 200 rows (the basis roads R1..R8 end to end, over
  and over, so every region is one of the paper's 5x5 regions);
* number of primitives ``N``: 8, 16, 32, 64 (random epsilon-soft tables, seeded);
* horizon ``H``: 3, 4, 5, 6 (the driver's observations number ``W * 5 * (H + 1) ** W``).

Each point runs in a fresh process (``multiprocessing``, spawn): Algorithm 2 on every region
of the road (:func:`nature_game.learning.composition.compose_road`, the full run's ``games = 8`` and
``steps = 25`` and ``--iterations`` rounds, 1,000 by default as in the full run) and then the
assessment of the ``N`` primitives and the composite
(:func:`nature_game.learning.assessment.assess`,
the full run's 4,500 steps and 10 seeds). It reports each stage's wall-clock time and the
peak memory the stage allocates (``tracemalloc``, which numpy's arrays report to), beyond the
primitives' tables, which exist before it. The table is printed as Markdown and the plot
written to ``--out``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
import tracemalloc
from collections.abc import Callable

import numpy as np
import pandas as pd

DEFAULTS = {"length": 25, "primitives": 8, "horizon": 5}
SWEEPS = {
    "length": (5, 10, 25, 50, 100, 200),
    "primitives": (8, 16, 32, 64),
    "horizon": (3, 4, 5, 6),
}


def _traced(run: Callable[[], object]) -> tuple[object, float]:
    """``run()`` under tracemalloc: its result and the peak MiB it allocated above the start."""
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        result = run()
        return result, (tracemalloc.get_traced_memory()[1] - base) / 2**20
    finally:
        tracemalloc.stop()


def _timed(run: Callable[[], object]) -> tuple[object, float]:
    start = time.perf_counter()
    result = run()
    return result, time.perf_counter() - start


def point(length: int, primitives: int, horizon: int, iterations: int) -> dict[str, float]:
    """One configuration's composition and assessment: seconds and peak MiB of each.

    The times come from a plain run; the memory from a second run of each stage under
    ``tracemalloc`` (numpy's arrays are traced), with 50 iterations of Algorithm 2 and 500
    assessment steps: what the stages hold does not grow with either.
    """
    import scenarios
    from nature_game.game.road import Road
    from nature_game.game.rules import Rules
    from nature_game.learning.assessment import assess
    from nature_game.learning.composition import compose_road
    from nature_game.policies.nature import nature_policy
    from nature_game.policies.tabular import StateSpace, TabularPolicy

    basis = [scenarios.get(name) for name in scenarios.BASIS]
    road = Road.concatenate(basis[k % len(basis)] for k in range(length // 5))
    rules = Rules(road, horizon=horizon)
    space = StateSpace.of(rules)
    rng = np.random.default_rng(0)
    library = {
        f"p{i}": TabularPolicy(0.9 * rng.dirichlet(np.ones(3), space.n_states) + 0.1 / 3, space)
        for i in range(primitives)
    }
    compose_seed, assess_seed = np.random.SeedSequence(0).spawn(2)

    def composing(rounds: int) -> Callable[[], object]:
        return lambda: compose_road(
            library,
            rules,
            lambda: nature_policy("mixture"),
            road="growth",
            iterations=rounds,
            games=8,
            steps=25,
            seed=compose_seed,
        )

    def assessing(steps: int, composition) -> Callable[[], object]:
        policies = {**library, "composite": composition.policy(library)}
        return lambda: assess(
            policies,
            rules,
            lambda: nature_policy("mixture"),
            road="growth",
            steps=steps,
            seeds=10,
            seed=assess_seed,
        )

    composition, compose_seconds = _timed(composing(iterations))
    _, assess_seconds = _timed(assessing(4500, composition))
    _, compose_mib = _traced(composing(min(iterations, 50)))
    _, assess_mib = _traced(assessing(500, composition))
    return {
        "states": space.n_states,
        "regions": road.n_regions,
        "compose_s": compose_seconds,
        "compose_mib": compose_mib,
        "assess_s": assess_seconds,
        "assess_mib": assess_mib,
    }


def _run(args: tuple[int, int, int, int]) -> dict[str, float]:
    return point(*args)


def growth(iterations: int) -> pd.DataFrame:
    """Every point of the three sweeps, each in its own process."""
    rows = []
    context = multiprocessing.get_context("spawn")
    for varied, values in SWEEPS.items():
        for value in values:
            sizes = {**DEFAULTS, varied: value}
            with context.Pool(1) as pool:
                result = pool.apply(
                    _run,
                    ((sizes["length"], sizes["primitives"], sizes["horizon"], iterations),),
                )
            rows.append({"varied": varied, **sizes, **result})
            print(f"{varied:10s} {value:4d}: {result}", flush=True)
    return pd.DataFrame(rows)


def markdown(frame: pd.DataFrame) -> str:
    """The frame as a Markdown table (numbers right-aligned, one decimal for floats)."""

    def cell(value: object) -> str:
        return (
            f"{value:,.1f}"
            if isinstance(value, float)
            else f"{value:,}"
            if isinstance(value, int)
            else str(value)
        )

    lines = ["| " + " | ".join(frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(cell(v) for v in row) + " |")
    return "\n".join(lines)


def fit(frame: pd.DataFrame, varied: str, column: str) -> float:
    """The exponent ``b`` of a least-squares fit ``cost ~ size ** b`` over one sweep."""
    rows = frame[frame["varied"] == varied]
    size = rows["states"] if varied == "horizon" else rows[varied]
    return float(np.polyfit(np.log(size), np.log(rows[column]), 1)[0])


def plot(frame: pd.DataFrame, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import seaborn as sns

    long = frame.melt(
        id_vars=["varied", "length", "primitives", "horizon", "states"],
        value_vars=["compose_s", "assess_s", "compose_mib", "assess_mib"],
        var_name="measure",
    )
    long["size"] = np.select(
        [long["varied"] == "length", long["varied"] == "primitives"],
        [long["length"], long["primitives"]],
        long["states"],
    )
    long["kind"] = np.where(long["measure"].str.endswith("_s"), "time (s)", "peak memory (MiB)")
    long["stage"] = long["measure"].str.split("_").str[0]
    with sns.axes_style("whitegrid"):
        grid = sns.relplot(
            long,
            x="size",
            y="value",
            hue="stage",
            col="varied",
            row="kind",
            kind="line",
            marker="o",
            facet_kws={"sharex": False, "sharey": False},
            height=2.6,
            aspect=1.3,
        )
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    grid.set(xscale="log", yscale="log")
    words = {"length": "road rows", "primitives": "primitives", "horizon": "states (H = 3..6)"}
    for (kind, varied), ax in grid.axes_dict.items():
        ax.set_xlabel(words[varied])
        ax.set_ylabel(kind)
        ax.set_title(f"{kind} against {words[varied]}", size=9)
        ax.xaxis.set_major_formatter(ScalarFormatter())
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_minor_formatter(NullFormatter())
    grid.figure.subplots_adjust(hspace=0.45, wspace=0.3)
    grid.figure.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(grid.figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=1000, help="Algorithm 2's T")
    parser.add_argument("--out", default="benchmarks/growth.png", help="the plot")
    parser.add_argument("--table", default="benchmarks/growth.csv", help="the figures, as CSV")
    parser.add_argument("--replot", action="store_true", help="redraw the plot from --table")
    args = parser.parse_args()
    if args.replot:
        frame = pd.read_csv(args.table)
    else:
        frame = growth(args.iterations)
        frame.to_csv(args.table, index=False)
    columns = ["varied", "length", "primitives", "horizon", "states", "regions"]
    shown = frame[[*columns, "compose_s", "compose_mib", "assess_s", "assess_mib"]]
    print(markdown(shown))
    for varied in SWEEPS:
        exponents = {
            c: fit(frame, varied, c) for c in ("compose_s", "compose_mib", "assess_s", "assess_mib")
        }
        print(
            f"{varied}: cost ~ size^b with b = "
            + ", ".join(f"{c} {b:.2f}" for c, b in exponents.items())
        )
    plot(frame, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
