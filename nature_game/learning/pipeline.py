"""The paper's whole procedure, stage by stage: ``nature-game reproduce`` and its parts.

1. **demonstrate**: the expert drives each basis road ``R1`` .. ``R8`` against the
   paper's nature; its trajectories are recorded (``demonstrations.parquet``).
2. **train**: MWAL (Algorithm 1) learns a primitive per basis road from the
   expert's feature expectations, with MC control as its inner solver (or,
   with ``solver="exact"``, value iteration on the exact model, and exact
   feature expectations); the primitives and what was measured of them form a
   library (``primitives/``).
3. **compose**: Algorithm 2 mixes the primitives region by region on ``fig4``,
   ``fig5`` and the assessment roads ``a`` .. ``k`` (``composition.parquet``).
4. **assess**: the eight primitives and each road's composite drive the
   assessment roads (``assessment.parquet``).
5. **report**: figures after the paper's 3, 4, 5, 7 and 8 in ``report.html``.

Every random draw comes from one master seed: stage ``s`` of task ``i`` (a road)
draws from ``SeedSequence(seed, spawn_key=(s, i))``, so results do not depend on
how many processes run the tasks (``jobs``) or in which order they finish.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import scenarios
from agents import learner_class
from nature_game import __version__
from nature_game.base.errors import ParameterError
from nature_game.base.rundir import Layout, ResultsDirectoryError, writing
from nature_game.base.workers import TaskPool, task_pool
from nature_game.game.features import feature_map
from nature_game.game.rules import Rules
from nature_game.learning import demonstrations as demos
from nature_game.learning.assessment import assess, exploitabilities
from nature_game.learning.composition import CONTEXTS, MODES, Composition, compose_road, other_mode
from nature_game.learning.exact_solver import SOLVERS, ExactSolver
from nature_game.learning.mc_control import MonteCarloControl
from nature_game.learning.mwal import mwal
from nature_game.learning.primitives import (
    MANIFEST,
    Library,
    lane_use_table,
    load_library,
    rules_signature,
)
from nature_game.policies.expert import Expert
from nature_game.policies.feature_rollouts import feature_expectations
from nature_game.policies.nature import PAPER_STRATEGIES, nature_policy, strategy_set, terrain_of
from nature_game.policies.policy import Policy
from nature_game.policies.rollout import rollout

__all__ = [
    "ASSESSMENT",
    "COMPOSED_ROADS",
    "COMPOSITION",
    "LIBRARY",
    "QUICK",
    "RUN",
    "RunDirectoryError",
    "Settings",
    "assess_roads",
    "compose_roads",
    "demonstrate",
    "library_layout",
    "reproduce",
    "train",
]

#: The roads the composition stage runs on: the paper's two scenarios and the assessment set.
COMPOSED_ROADS: tuple[str, ...] = ("fig4", "fig5", *scenarios.ASSESSMENT)
_STAGES = {"demonstrate": 0, "train": 1, "compose": 2, "assess": 3}
_RUN_FILE = "run.json"

Progress = Callable[[str, int, int], None]


#: An output directory the run must not write
#: (:class:`nature_game.base.rundir.ResultsDirectoryError`).
RunDirectoryError = ResultsDirectoryError


def _names(text: str) -> list[str]:
    """The names of a comma-separated list."""
    return [name.strip() for name in text.split(",")] if text.strip() else []


@dataclass(frozen=True)
class Settings:
    """Everything that decides a run's results, besides the roads.

    The defaults are the full run; :data:`QUICK` is a smaller run of the same
    pipeline. ``nature`` is nature's car strategy in every stage (the paper's
    ``mixture`` by default) and ``mode`` the composite's (the assessment drives the
    composite of the other mode beside it, as ``composite (MODE)``). ``regions`` is
    where composition plays a region's games (:data:`~nature_game.learning.composition.CONTEXTS`):
    ``"in-context"``, where it lies on the road, or ``"isolated"``, as a road of its
    own. ``driver_learner`` is
    composition's learner (the paper's ``mw``); with a ``nature_learner``,
    nature learns too, over the paper's three car strategies, instead of playing
    ``nature`` at every step.

    ``solver`` is MWAL's inner solver: ``"mc"``, the paper's Monte Carlo control
    with ``mu`` estimated from ``mu_games`` rollouts, or ``"exact"``, value
    iteration on the exact model (:class:`~nature_game.learning.exact_solver.ExactSolver`,
    epsilon-soft with ``epsilon``) with exact ``mu``; with ``"exact"`` and isolated
    regions, composition's action-mixture mode also uses exact state occupancies
    (those of each region alone; in context, the occupancies are the visits of the
    region's rows in the payoff games). The
    ``mc_*`` settings are MC control's, unused by ``"exact"``.
    """

    seed: int = 0
    features: str = "lanes"
    gamma: float = 0.9
    nature: str = "mixture"
    expert_epsilon: float = 0.1
    demo_games: int = 256
    demo_steps: int = 90
    mwal_iterations: int = 30
    solver: str = "mc"
    epsilon: float = 0.1
    mc_games: int = 2048
    mc_credit: int = 60
    mc_sweeps: int = 8
    mc_warm_sweeps: int = 3
    mc_resolution: int = 2
    mu_games: int = 512
    eval_games: int = 256
    eval_steps: int = 100
    compose_iterations: int = 1000
    compose_games: int = 8
    compose_steps: int = 25
    driver_learner: str = "mw"
    nature_learner: str | None = None
    nature_cars: str = ",".join(PAPER_STRATEGIES)
    terrain: str = "fixed"
    mode: str = "switch"
    regions: str = "in-context"
    assess_steps: int = 4500
    assess_seeds: int = 10

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ParameterError(
                f"unknown solver {self.solver!r}: choose one of {', '.join(SOLVERS)}"
            )
        feature_map(self.features)
        self.game_nature()  # nature, with the terrain it is given
        learner_class(self.driver_learner)
        if self.nature_learner is not None:
            learner_class(self.nature_learner)
        self.strategies()  # checks nature_cars and terrain
        if self.mode not in MODES:
            raise ParameterError(f"mode must be one of {', '.join(MODES)}, not {self.mode!r}")
        if self.regions not in CONTEXTS:
            raise ParameterError(
                f"regions must be one of {', '.join(CONTEXTS)}, not {self.regions!r}"
            )
        if self.demo_steps < 1 or self.mwal_iterations < 1 or self.compose_iterations < 1:
            raise ParameterError("steps and iterations must be positive")

    def replace(self, **changes: Any) -> Settings:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    def strategies(self) -> dict[str, Callable[[], Policy]]:
        """Nature's pure strategies in the game against nature (:func:`strategy_set`).

        Every car strategy of ``nature_cars`` with every terrain strategy of ``terrain``
        (comma-separated names); what a nature learner mixes.
        """
        return strategy_set(_names(self.nature_cars), _names(self.terrain))

    def game_nature(self) -> Policy:
        """Nature's policy in the game against nature when it does not learn.

        ``nature``'s cars at every step; the terrain of ``terrain`` (one strategy, or a
        uniformly random one of several at each region the driver enters).
        """
        terrain = _names(self.terrain)
        return nature_policy(
            self.nature, terrain=None if terrain == ["fixed"] else terrain_of(terrain)
        )

    def game_rules(self, road: str | Any) -> Rules:
        """The game against nature on ``road``: terrain control on when nature may change it."""
        return Rules(scenarios.resolve(road), terrain_control=_names(self.terrain) != ["fixed"])

    def as_dict(self) -> dict[str, Any]:
        """The settings as a plain dict (for ``run.json`` and the library manifest)."""
        return dataclasses.asdict(self)


#: The quick run: the same pipeline, small (for tests and a first look).
QUICK = Settings(
    demo_games=64,
    mwal_iterations=4,
    mc_games=512,
    mc_credit=20,
    mc_sweeps=3,
    mc_warm_sweeps=1,
    mu_games=128,
    eval_games=64,
    compose_iterations=100,
    compose_games=4,
    compose_steps=10,
    assess_steps=1000,
    assess_seeds=3,
)


def _seed(settings: Settings, stage: str, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(settings.seed, spawn_key=(_STAGES[stage], index))


def _rules(road: str | Any) -> Rules:
    return Rules(scenarios.resolve(road))


# -- running tasks, here or in processes ----------------------------------------------

#: The worker processes of the stages run inside :func:`workers` (none: each stage starts its own).
_WORKERS: ContextVar[TaskPool | None] = ContextVar("nature_game_workers", default=None)


@contextmanager
def workers(jobs: int) -> Iterator[TaskPool | None]:
    """One pool of ``jobs`` worker processes for every stage run inside the block (it yields it).

    A spawned worker takes seconds to import the project, so :func:`reproduce` runs its
    four stages on one pool rather than a pool each (which cost 12 s a stage on this
    project's 2-core machine). Outside such a block a parallel stage starts its own pool.
    Inside one the block's pool is used (and yielded), whatever the stage's ``jobs`` (above
    1); with ``jobs`` 1 and no pool around, it yields ``None``.
    """
    around = _WORKERS.get()
    if jobs <= 1 or around is not None:
        yield around
        return
    with task_pool(jobs) as pool:
        token = _WORKERS.set(pool)
        try:
            yield pool
        finally:
            _WORKERS.reset(token)


def _run(
    function: Callable[..., Any],
    arguments: Sequence[tuple[Any, ...]],
    *,
    shared: dict[str, Any],
    jobs: int,
    stage: str,
    progress: Progress | None,
    costs: Sequence[float] | None = None,
) -> list[Any]:
    """``function(shared, *args)`` for every ``args``, in order, on ``jobs`` processes.

    With ``costs`` (one per task, a guess of its time) the tasks are handed to the
    workers the costliest first (Graham's LPT rule: the last task to finish is then a
    short one), the results still in the order of ``arguments``; a task's result does not
    depend on when it ran (its seed is its index's).
    """
    total = len(arguments)
    if progress:
        progress(stage, 0, total)
    if jobs <= 1 or total <= 1:
        tasks: Iterator[Any] = (function(shared, *args) for args in arguments)
        return _collect(tasks, stage, total, progress)
    order = list(range(total))
    if costs is not None:
        order.sort(key=lambda task: -costs[task])
    with workers(min(jobs, total)) as pool:
        done = pool.map(function, shared, [arguments[task] for task in order])
        results = _collect(done, stage, total, progress)
    in_order: list[Any] = [None] * total
    for task, result in zip(order, results, strict=True):
        in_order[task] = result
    return in_order


def _road_costs(roads: Sequence[str]) -> list[float]:
    """A guess of each road's task time, for :func:`_run`'s order: its number of rows."""
    return [float(scenarios.resolve(road).length) for road in roads]


def _collect(
    results: Iterator[Any], stage: str, total: int, progress: Progress | None
) -> list[Any]:
    """The ``total`` results of a stage's tasks, reported to ``progress`` as each comes."""
    collected = []
    for done, result in enumerate(results, start=1):
        collected.append(result)
        if progress:
            progress(stage, done, total)
    return collected


# -- the stages -----------------------------------------------------------------------


def _demonstrate_one(shared: dict[str, Any], index: int, road: str) -> pd.DataFrame:
    settings: Settings = shared["settings"]
    return demos.record(
        Expert(epsilon=settings.expert_epsilon),
        nature_policy(settings.nature),
        _rules(road),
        road=road,
        games=settings.demo_games,
        steps=settings.demo_steps,
        seed=_seed(settings, "demonstrate", index),
    )


def demonstrate(
    settings: Settings,
    roads: Sequence[str] = scenarios.BASIS,
    *,
    jobs: int = 1,
    progress: Progress | None = None,
) -> pd.DataFrame:
    """The expert's demonstrations on ``roads`` (stage 1)."""
    frames = _run(
        _demonstrate_one,
        list(enumerate(roads)),
        shared={"settings": settings},
        jobs=jobs,
        stage="demonstrate",
        progress=progress,
    )
    frame = pd.concat(frames, ignore_index=True)
    frame["road"] = frame["road"].astype(str)
    return frame


def _exact_solver(settings: Settings, rules: Rules, road: str) -> ExactSolver:
    """The exact solver of ``road``, or the model's own error, naming the road."""
    try:
        return ExactSolver(
            rules,
            nature_policy(settings.nature),
            settings.features,
            gamma=settings.gamma,
            epsilon=settings.epsilon,
        )
    except ParameterError as err:
        raise ParameterError(f"--solver exact cannot model road {road}: {err}") from None


def _train_one(shared: dict[str, Any], index: int, road: str) -> dict[str, Any]:
    settings: Settings = shared["settings"]
    frame: pd.DataFrame = shared["demonstrations"]
    rules = _rules(road)
    seed = _seed(settings, "train", index)
    solver_seed, mwal_seed, eval_seed = seed.spawn(3)
    expert_mu = demos.expert_feature_expectations(
        frame, road, rules, settings.features, gamma=settings.gamma, source=shared["source"]
    )
    evaluator = None
    if settings.solver == "exact":
        solver = evaluator = _exact_solver(settings, rules, road)
        learned_by = "MWAL (Algorithm 1), value iteration on the exact model"
    else:
        solver = MonteCarloControl(
            rules,
            nature_policy(settings.nature),
            settings.features,
            gamma=settings.gamma,
            epsilon=settings.epsilon,
            games=settings.mc_games,
            credit=settings.mc_credit,
            sweeps=settings.mc_sweeps,
            warm_sweeps=settings.mc_warm_sweeps,
            resolution=settings.mc_resolution,
            seed=solver_seed,
        )
        learned_by = "MWAL (Algorithm 1), MC control"
    result = mwal(
        solver,
        expert_mu,
        rules,
        nature_policy(settings.nature),
        settings.features,
        iterations=settings.mwal_iterations,
        gamma=settings.gamma,
        games=settings.mu_games,
        seed=mwal_seed,
        evaluator=evaluator,
    )
    policy = result.policy
    policy.metadata.update({"road": road, "learned_by": learned_by})
    mu_seed = eval_seed.spawn(1)[0]  # drawn either way: the rollouts below see the same seeds
    if evaluator is not None:
        apprentice_mu = evaluator.feature_expectations(policy)  # exact: se 0
    else:
        apprentice_mu = feature_expectations(
            policy,
            nature_policy(settings.nature),
            rules,
            settings.features,
            gamma=settings.gamma,
            games=settings.mu_games,
            seed=mu_seed,
        )
    # lane use and collisions "when being executed for 100 iterations on that road" (figure 3)
    usage = {}
    for driver, player, child in zip(
        ("expert", "apprentice"),
        (Expert(epsilon=settings.expert_epsilon), policy),
        eval_seed.spawn(2),
        strict=True,
    ):
        games = rollout(
            player,
            settings.nature,
            rules,
            games=settings.eval_games,
            steps=settings.eval_steps,
            seed=int(child.generate_state(1)[0]),
        )
        lane_use = games.filter(like="lane_use_").mean().to_numpy()
        usage[driver] = (lane_use, float(games["collisions"].sum() / games["steps"].sum()))
    log = result.log.assign(primitive=road)
    names = expert_mu.names
    features = pd.DataFrame(
        [
            (road, driver, name, float(m), float(s))
            for driver, fe in (("expert", expert_mu), ("apprentice", apprentice_mu))
            for name, m, s in zip(names, fe.mean, fe.se, strict=True)
        ],
        columns=["primitive", "driver", "feature", "mu", "se"],
    )
    return {"road": road, "policy": policy, "usage": usage, "log": log, "features": features}


def train(
    settings: Settings,
    demonstrations: pd.DataFrame,
    roads: Sequence[str] = scenarios.BASIS,
    *,
    source: str = "demonstrations",
    jobs: int = 1,
    progress: Progress | None = None,
) -> Library:
    """Learn a primitive per road from the demonstrations (stage 2)."""
    demos.check(demonstrations, source=source)
    results = _run(
        _train_one,
        list(enumerate(roads)),
        shared={"settings": settings, "demonstrations": demonstrations, "source": source},
        jobs=jobs,
        stage="train",
        progress=progress,
    )
    primitives = {r["road"]: r["policy"] for r in results}
    usage = lane_use_table(
        [
            (r["road"], driver, *r["usage"][driver])
            for r in results
            for driver in ("expert", "apprentice")
        ]
    )
    mwal_log = pd.concat([r["log"] for r in results], ignore_index=True)
    mwal_log = mwal_log[
        ["primitive", "iteration", "feature", "weight", "mu", "mu_expert", "game", "value"]
    ]
    features = pd.concat([r["features"] for r in results], ignore_index=True)
    tables = {"primitives.parquet": usage, "mwal.parquet": mwal_log, "features.parquet": features}
    return Library(primitives, settings.as_dict(), rules_signature(_rules(roads[0])), tables)


def _compose_one(shared: dict[str, Any], index: int, road: str) -> Composition:
    settings: Settings = shared["settings"]
    library: Library = shared["library"]
    rules = settings.game_rules(road)
    library.check_fits(rules, str(road))
    isolated = settings.regions == "isolated"
    return compose_road(
        library.primitives,
        rules,
        settings.game_nature,
        road=str(road),
        iterations=settings.compose_iterations,
        games=settings.compose_games,
        steps=settings.compose_steps,
        seed=_seed(settings, "compose", index),
        driver_learner=settings.driver_learner,
        nature_learner=settings.nature_learner,
        nature_strategies=settings.strategies(),
        occupancy="exact" if settings.solver == "exact" and isolated else "sampled",
        context=settings.regions,
        mode=settings.mode,
    )


def compose_roads(
    settings: Settings,
    library: Library,
    roads: Sequence[str] = COMPOSED_ROADS,
    *,
    jobs: int = 1,
    progress: Progress | None = None,
) -> dict[str, Composition]:
    """Algorithm 2 on every region of each road (stage 3)."""
    results = _run(
        _compose_one,
        list(enumerate(roads)),
        shared={"settings": settings, "library": library},
        jobs=jobs,
        stage="compose",
        progress=progress,
        costs=_road_costs(roads),
    )
    return {str(road): result for road, result in zip(roads, results, strict=True)}


def _assess_one(
    shared: dict[str, Any], index: int, road: str, composition: Composition
) -> pd.DataFrame:
    settings: Settings = shared["settings"]
    library: Library = shared["library"]
    policies = dict(library.primitives)
    policies["composite"] = composition.policy(library.primitives, mode=settings.mode)
    other = other_mode(settings.mode)
    policies[f"composite ({other})"] = composition.policy(library.primitives, mode=other)
    return assess(
        policies,
        settings.game_rules(road),
        settings.game_nature,
        road=road,
        steps=settings.assess_steps,
        seeds=settings.assess_seeds,
        seed=_seed(settings, "assess", index),
    )


def assess_roads(
    settings: Settings,
    library: Library,
    compositions: dict[str, Composition],
    roads: Sequence[str] = scenarios.ASSESSMENT,
    *,
    jobs: int = 1,
    progress: Progress | None = None,
) -> pd.DataFrame:
    """The primitives and each road's composites on the roads (stage 4).

    The composite of the run's mode is ``composite``; that of the other mode
    (:func:`other_mode`) drives beside it as ``composite (MODE)``. Each road's task
    gets its own composition: a process is sent what its roads need.
    """
    return _per_composed_road(
        _assess_one,
        "assess",
        compositions,
        roads,
        shared={"settings": settings, "library": library},
        jobs=jobs,
        progress=progress,
    )


def _per_composed_road(
    task: Callable[..., pd.DataFrame],
    stage: str,
    compositions: dict[str, Composition],
    roads: Sequence[str],
    *,
    shared: dict[str, Any],
    jobs: int,
    progress: Progress | None,
) -> pd.DataFrame:
    """``task(shared, index, road, composition)`` on every road, one table of them all."""
    missing = [r for r in roads if r not in compositions]
    if missing:
        raise ParameterError(f"no composition for road(s) {', '.join(missing)}: compose them first")
    frames = _run(
        task,
        [(index, road, compositions[road]) for index, road in enumerate(roads)],
        shared=shared,
        jobs=jobs,
        stage=stage,
        progress=progress,
        costs=_road_costs(roads),
    )
    return pd.concat(frames, ignore_index=True)


def _exploit_one(
    shared: dict[str, Any], index: int, road: str, composition: Composition
) -> pd.DataFrame:
    settings: Settings = shared["settings"]
    library: Library = shared["library"]
    policies = {"expert": Expert(), **library.primitives}
    policies["composite (mixture)"] = composition.policy(library.primitives, mode="mixture")
    policies["composite (switch)"] = composition.policy(library.primitives, mode="switch")
    return exploitabilities(
        policies,
        settings.game_rules(road),
        road=str(road),
        budgets=shared["budgets"],
        gamma=settings.gamma,
    )


def exploit_roads(
    settings: Settings,
    library: Library,
    compositions: dict[str, Composition],
    roads: Sequence[str],
    *,
    budgets: Sequence[float] = (0.5, 1.0),
    jobs: int = 1,
    progress: Progress | None = None,
) -> pd.DataFrame:
    """The exploitability of the expert, the primitives and both composites, per road.

    :func:`~nature_game.learning.assessment.exploitabilities` at each budget, with the
    run's ``gamma``, on each road's exact model; the ``switch`` composite, which has no
    action probabilities per state, bracketed (``docs/exact.md``).
    """
    return _per_composed_road(
        _exploit_one,
        "exploit",
        compositions,
        roads,
        shared={"settings": settings, "library": library, "budgets": tuple(budgets)},
        jobs=jobs,
        progress=progress,
    )


# -- the output directories ---------------------------------------------------------------

#: What ``reproduce`` writes (:mod:`nature_game.base.rundir` replaces these names, and only these).
RUN = Layout(
    "run",
    _RUN_FILE,
    (
        _RUN_FILE,
        "demonstrations.parquet",
        "primitives",
        "primitives.parquet",
        "mwal.parquet",
        "features.parquet",
        "composition.parquet",
        "composites.parquet",
        "composition_nature.parquet",
        "assessment.parquet",
        "report.html",
        "report.md",
        "figures",
    ),
)
#: What ``train`` writes: the library (:meth:`Library.save`: a ``ROAD.npz`` per primitive,
#: added by :func:`library_layout`) and the demonstrations it learned from.
LIBRARY = Layout(
    "primitive library",
    MANIFEST,
    (MANIFEST, "primitives.parquet", "mwal.parquet", "features.parquet", "demonstrations.parquet"),
    patterns=("*.npz",),
)
#: What ``compose --out`` writes.
COMPOSITION = Layout(
    "composition",
    "composition.parquet",
    ("composition.parquet", "composites.parquet", "composition_nature.parquet"),
)
#: What ``assess --out`` writes.
ASSESSMENT = Layout(
    "assessment", "assessment.parquet", ("assessment.parquet", "exploitability.parquet")
)


def library_layout(roads: Sequence[str]) -> Layout:
    """:data:`LIBRARY` with the policy file of each road's primitive."""
    return LIBRARY.with_names(f"{road}.npz" for road in roads)


def _write_parquet(frame: pd.DataFrame, path: Path) -> None:
    frame.to_parquet(path, index=False)


def final_weights(compositions: Iterable[Composition]) -> pd.DataFrame:
    """Each road's final weights ``w(T+1)``: one row per road, region and primitive."""
    rows = [
        (c.road, region, name, float(w))
        for c in compositions
        for region, weights in enumerate(c.weights)
        for name, w in zip(c.names, weights, strict=True)
    ]
    return pd.DataFrame(rows, columns=["road", "region", "primitive", "weight"])


def reproduce(
    out: str | os.PathLike[str],
    settings: Settings,
    *,
    jobs: int = 1,
    primitives: str | os.PathLike[str] | None = None,
    demonstrations: str | os.PathLike[str] | None = None,
    force: bool = False,
    progress: Progress | None = None,
    finish: Callable[[Path, str, TaskPool | None], object] | None = None,
) -> Path:
    """Run the whole procedure and write its results to ``out`` (see the module docstring).

    Args:
        out: the results directory.
        settings: the run's settings (:class:`Settings`, or :data:`QUICK`).
        jobs: processes for the parallel stages; results do not depend on it.
        primitives: reuse the library in this directory instead of learning one.
        demonstrations: learn from these demonstrations instead of recording the expert's.
        force: replace an earlier run in ``out``.
        progress: called as ``progress(stage, done, total)``.
        finish: called as ``finish(directory, name, pool)`` once every table and ``run.json``
            are written in the staging ``directory``, before the commit, so what it writes is
            committed with the run (``name`` is the run's, ``out``'s name; ``pool`` the
            stages' worker pool, ``None`` with ``jobs`` 1): the command line writes the
            report so (:func:`analysis.reports.reproduce.write_report`, its figures drawn on
            the pool).

    Returns:
        ``out``. The run is built in a staging directory and committed whole when it has
        finished (:mod:`nature_game.base.rundir`: ``out`` is locked meanwhile, and holds the old run
        or the new one at every instant); a failure or an interrupt leaves ``out`` as it was.
    """
    out = Path(out)
    library = load_library(primitives, expect=scenarios.BASIS) if primitives is not None else None
    if library is not None:
        library.check_fits(_rules("R1"), "R1")
    given = demos.load(demonstrations) if demonstrations is not None else None
    with writing(out, RUN, force=force) as output:
        tmp = output.staging
        timings: dict[str, float] = {}
        with workers(jobs) as pool:  # one pool for the four stages and the report (see workers)
            started = time.perf_counter()
            frame = (
                given if given is not None else demonstrate(settings, jobs=jobs, progress=progress)
            )
            timings["demonstrate"] = time.perf_counter() - started
            demos.save(frame, tmp / "demonstrations.parquet")
            started = time.perf_counter()
            if library is None:
                library = train(
                    settings,
                    frame,
                    source=str(demonstrations or "the expert's demonstrations"),
                    jobs=jobs,
                    progress=progress,
                )
            timings["train"] = time.perf_counter() - started
            library.save(tmp / "primitives")
            for name in ("primitives.parquet", "mwal.parquet", "features.parquet"):
                if name in library.tables:
                    _write_parquet(library.tables[name], tmp / name)
            started = time.perf_counter()
            compositions = compose_roads(settings, library, jobs=jobs, progress=progress)
            timings["compose"] = time.perf_counter() - started
            _write_parquet(
                pd.concat([c.log for c in compositions.values()], ignore_index=True),
                tmp / "composition.parquet",
            )
            _write_parquet(final_weights(compositions.values()), tmp / "composites.parquet")
            nature_logs = [c.nature_log for c in compositions.values() if c.nature_log is not None]
            if nature_logs:
                _write_parquet(
                    pd.concat(nature_logs, ignore_index=True), tmp / "composition_nature.parquet"
                )
            started = time.perf_counter()
            assessment = assess_roads(settings, library, compositions, jobs=jobs, progress=progress)
            timings["assess"] = time.perf_counter() - started
            _write_parquet(assessment, tmp / "assessment.parquet")

            run = {
                "seed": settings.seed,
                "quick": settings == QUICK.replace(seed=settings.seed),
                "version": __version__,
                "settings": settings.as_dict(),
                "jobs": jobs,
                "primitives_from": str(primitives) if primitives is not None else None,
                "demonstrations_from": str(demonstrations) if demonstrations is not None else None,
                "road_lengths": {name: scenarios.get(name).length for name in COMPOSED_ROADS},
                "stages": timings,
            }
            if finish is not None:
                started = time.perf_counter()
                (tmp / _RUN_FILE).write_text(json.dumps(run, indent=2), encoding="utf-8")
                finish(tmp, output.name, pool)  # the run's name, not the staging directory's
                timings["report"] = time.perf_counter() - started
        (tmp / _RUN_FILE).write_text(json.dumps(run, indent=2), encoding="utf-8")
        return output.commit()
