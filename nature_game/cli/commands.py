"""The ``nature-game`` command.

Subcommands:

* ``nature-game roads [ROAD ...]`` lists the built-in roads (or the named roads
  and road files), drawn;
* ``nature-game play ROAD --nature STRATEGY [--steps N] [--seed S] [--png FILE]``
  shows an episode of a driver against a nature strategy as text, and writes
  its frames as one image where asked;
* ``nature-game reproduce --out DIR [--quick] [--seed N] [--jobs N] [--primitives DIR]
  [--solver mc|exact]`` runs the paper's whole procedure (:mod:`nature_game.learning.pipeline`);
* ``nature-game train``, ``nature-game compose ROAD`` and ``nature-game assess``
  run its stages one at a time;
* ``nature-game claims --out DIR --seeds N`` runs it on many seeds and generated roads and
  judges the paper's claims (:mod:`nature_game.cli.claims`);
* ``nature-game equilibrium --payoffs FILE`` and ``nature-game metagame ROAD`` solve and
  estimate meta-games;
* ``nature-game exploit ROAD --driver D [--budget P] [--gamma G]`` prints, as JSON, a
  driver's exact value against the paper's nature and against nature's exact best response
  (:mod:`nature_game.exact.best_response`);
* ``nature-game minimax ROAD [--budget P] [--gamma G] [--out DIR]`` prints, as JSON, the
  game's exact value (:mod:`nature_game.exact.minimax`) and writes its two policies;
* ``nature-game grow ROAD --primitives DIR --out DIR [--epsilon E] [--rounds K] [--budget P]``
  grows a primitive library by the double oracle (:mod:`nature_game.learning.growth`);
* ``nature-game tournament``, ``nature-game selfplay`` and ``nature-game report DIR``
  (:mod:`nature_game.cli.learning`) play learners against each other and report.

Bad input (an unknown road or strategy, a malformed road file) ends the
command with a one-line error and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import functools
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import scenarios
from nature_game.base.errors import NatureGameError
from nature_game.cli import claims as claims_command
from nature_game.cli.learning import add_commands as add_learning_commands
from nature_game.cli.types import OneLineParser
from nature_game.cli.types import csv_file as _csv
from nature_game.cli.types import integer as _integer
from nature_game.cli.types import names as _names
from nature_game.cli.types import png_file as _png
from nature_game.cli.types import positive as _positive
from nature_game.cli.types import probabilities as _probabilities
from nature_game.cli.types import probability as _probability
from nature_game.cli.types import seed as _seed
from nature_game.envs import render
from nature_game.envs.multilane import env as make_env
from nature_game.game.road import Road
from nature_game.game.rules import Rules
from nature_game.policies.nature import CAR_STRATEGIES, TERRAIN_STRATEGIES, nature_policy
from nature_game.policies.policy import facing
from nature_game.policies.rollout import DRIVERS, driver_policy

# the pipeline's commands import their modules when they run, so that `roads`
# and `play` start quickly

__all__ = ["main"]


def _road_drawing(road: Road, label: str) -> str:
    parts = scenarios.composition(label) if label in scenarios.names() else ()
    regions = f"{road.n_regions} region" + ("s" if road.n_regions > 1 else "")
    header = f"{label}: {road.length} rows x {road.lanes} lanes, {regions}"
    if len(parts) > 1:
        header += f" ({', '.join(parts)})"
    lines = [header]
    for row, text in zip(range(road.length - 1, -1, -1), road.to_text().splitlines(), strict=True):
        region_start = row % road.region_length == 0
        lines.append(
            f"  {row:>3} {text}" + (f"   <- region {road.region_of(row)}" if region_start else "")
        )
    return "\n".join(lines)


def _cmd_roads(args: argparse.Namespace) -> int:
    for k, name in enumerate(args.roads or scenarios.names()):
        road = scenarios.get(name)
        print(("\n" if k else "") + _road_drawing(road, str(name)))
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    env = make_env(
        road=args.road,
        terrain_control=args.terrain != "fixed" or args.terrain_control,
        max_steps=args.steps,
        render_mode="ansi",
    )
    rules = env.unwrapped.rules
    engine = env.unwrapped.engine
    # the seeding of nature_game.rollout: start lane, nature, driver
    start, nature_seed, driver_seed = np.random.SeedSequence(args.seed).spawn(3)
    nature = nature_policy(args.nature, terrain=args.terrain, p=args.p, seed=nature_seed)
    driver = driver_policy(args.driver, seed=driver_seed)
    nature = facing(nature, driver).bind(rules)  # a nature that answers its driver is told it
    driver.bind(rules)
    if args.png:
        from nature_game.cli import memory

        memory.check(
            memory.PROCESS_BYTES + memory.frames_bytes(rules, args.steps + 1),
            f"play --png with {args.steps} steps ({args.steps + 1} frames)",
        )
    env.reset(seed=start)
    frames = [render.image(engine)] if args.png else []
    print(f"{args.driver} driver against nature's {args.nature} on {args.road}")
    print(env.render())
    totals = {"deviation": 0, "collision": 0}
    reward = 0.0
    for agent in env.agent_iter():
        observation, _, termination, truncation, info = env.last()
        if termination or truncation:
            env.step(None)
            continue
        policy = nature if agent == "nature_0" else driver
        env.step(policy.act(observation, info))
        if agent == "driver_0":
            step_info = env.infos["driver_0"]
            for key in totals:
                totals[key] += step_info[key]
            reward += env.rewards["driver_0"]
            print(env.render())
            if args.png:
                frames.append(render.image(engine))
    print(
        f"{args.steps} steps: {totals['deviation']} off the road, {totals['collision']} "
        f"collisions, total reward {reward:g}"
    )
    if args.png:
        import matplotlib.image

        sheet = render.filmstrip(frames, columns=args.columns)
        matplotlib.image.imsave(args.png, sheet)
        print(f"wrote {len(frames)} frames to {args.png}")
    return 0


def _settings(args: argparse.Namespace):
    from nature_game.learning.composition import CONTEXTS, MODES
    from nature_game.learning.pipeline import QUICK, Settings

    base = QUICK if args.quick else Settings()
    changes = {"seed": args.seed, "features": args.features, "nature": args.nature_strategy}
    for option in ("driver_learner", "nature_learner", "solver"):
        if getattr(args, option, None) is not None:
            changes[option] = getattr(args, option)
    if getattr(args, "mode", None):
        if args.mode not in MODES:
            raise NatureGameError(f"--mode must be one of {', '.join(MODES)}, not {args.mode!r}")
        changes["mode"] = args.mode
    if getattr(args, "regions", None):
        if args.regions not in CONTEXTS:
            raise NatureGameError(
                f"--regions must be one of {', '.join(CONTEXTS)}, not {args.regions!r}"
            )
        changes["regions"] = args.regions
    for option, field in (("nature_terrain", "terrain"), ("nature_cars", "nature_cars")):
        if getattr(args, option, None) is not None:
            changes[field] = ",".join(getattr(args, option))
    for option, field in (
        ("iterations", "compose_iterations"),
        ("steps", "assess_steps"),
        ("seeds", "assess_seeds"),
    ):
        value = getattr(args, option, None)
        if value is not None:
            changes[field] = value
    return base.replace(**changes)


def _compose_games(settings, road) -> int:
    """The payoff games of a region per primitive and iteration (in context: its passes)."""
    from nature_game.learning.composition import region_passes

    if settings.regions == "isolated":
        return settings.compose_games
    return region_passes(
        road.region_length, games=settings.compose_games, steps=settings.compose_steps
    )


def _check_memory(
    what: str,
    settings,
    *,
    primitives: int = len(scenarios.BASIS),
    compose: Sequence[str] = (),
    assess: Sequence[str] = (),
    tasks: int = 1,
    jobs: int = 1,
) -> None:
    """Refuse a pipeline run needing more memory than the machine has (:mod:`.memory`).

    The command's process and its workers (``--jobs``, at most one per task), the
    largest road's composition or assessment in each worker at once, and every road's
    composition's log kept to the end.
    """
    from nature_game.cli import memory

    learns = settings.nature_learner is not None
    natures = len(settings.strategies()) if learns else 1
    workers = min(jobs, tasks) if jobs > 1 else 0
    compositions = [
        memory.composition_bytes(
            settings.game_rules(road),
            iterations=settings.compose_iterations,
            primitives=primitives,
            natures=natures,
            games=_compose_games(settings, scenarios.resolve(road)),
            learns=learns,
        )
        for road in compose
    ]
    assessments = [  # the primitives and the composite in both modes
        memory.engine_bytes(settings.game_rules(road), settings.assess_seeds * (primitives + 2))
        for road in assess
    ]
    peaks = [peak for peak, _ in compositions]
    largest = max([*peaks, *assessments], default=0)
    kept = sum(log for _, log in compositions)
    need = memory.PROCESS_BYTES * (1 + workers) + largest * max(1, workers) + kept
    memory.check(need, what)


class _Bars:
    """Progress bars (tqdm, on standard error) for the pipeline's stages."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bars: dict[str, object] = {}

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        bar = self.bars.get(stage)
        if bar is None:
            bar = self.bars[stage] = tqdm(total=total, desc=f"{stage:>11}", unit="road", leave=True)
        bar.n = done
        bar.refresh()
        if done >= total:
            bar.close()

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()


def _with_bars(args: argparse.Namespace, run):
    bars = _Bars(not args.no_progress)
    try:
        return run(bars)
    finally:
        bars.close()


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from analysis.reports.reproduce import write_report
    from nature_game.learning.pipeline import COMPOSED_ROADS, reproduce

    settings = _settings(args)
    _check_memory(
        f"reproduce with --jobs {args.jobs}",
        settings,
        compose=COMPOSED_ROADS,
        assess=scenarios.ASSESSMENT,
        tasks=len(COMPOSED_ROADS),
        jobs=args.jobs,
    )
    out = _with_bars(
        args,
        lambda bars: reproduce(
            args.out,
            settings,
            jobs=args.jobs,
            primitives=args.primitives,
            demonstrations=args.demonstrations,
            force=args.force,
            progress=bars,
            finish=lambda directory, name, pool: write_report(directory, name=name, pool=pool),
        ),
    )
    print(f"wrote the run to {out} (open {out / 'report.html'})")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from nature_game.base.rundir import writing
    from nature_game.learning import demonstrations as demos
    from nature_game.learning.pipeline import demonstrate, library_layout, train

    settings = _settings(args)
    roads = args.roads or list(scenarios.BASIS)
    for road in roads:
        scenarios.get(road)
    _check_memory(f"train with --jobs {args.jobs}", settings, tasks=len(roads), jobs=args.jobs)
    given = demos.load(args.demonstrations) if args.demonstrations else None
    with writing(args.out, library_layout(roads), force=args.force) as output:

        def run(bars):
            frame = (
                given
                if given is not None
                else demonstrate(settings, roads, jobs=args.jobs, progress=bars)
            )
            return frame, train(
                settings,
                frame,
                roads,
                source=str(args.demonstrations or "the expert"),
                jobs=args.jobs,
                progress=bars,
            )

        frame, library = _with_bars(args, run)
        library.save(output.staging)
        demos.save(frame, output.staging / "demonstrations.parquet")
        out = output.commit()
    table = library.tables["primitives.parquet"]
    summary = (
        table.groupby(["primitive", "driver"], sort=False)["collisions_per_step"].first().unstack()
    )
    print(f"wrote {len(library.primitives)} primitives to {out}")
    print("collisions per step:\n" + summary.round(4).to_string())
    return 0


def _library(args: argparse.Namespace):
    from nature_game.learning.primitives import load_library

    return load_library(args.primitives)


def _output(out: Path | None, layout, force: bool):
    """The results directory ``out`` opened for writing, checked first (none without --out)."""
    import contextlib

    from nature_game.base.rundir import writing

    return contextlib.nullcontext() if out is None else writing(out, layout, force=force)


def _write_tables(output, tables: dict) -> None:
    if output is None:
        return
    for name, table in tables.items():
        table.to_parquet(output.staging / name, index=False)
    print(f"wrote {', '.join(tables)} to {output.commit()}")


def _cmd_compose(args: argparse.Namespace) -> int:
    import pandas as pd

    from nature_game.learning.pipeline import COMPOSITION, compose_roads, final_weights

    settings = _settings(args)
    library = _library(args)
    road = scenarios.resolve(args.road)
    label = road.name or str(args.road)
    library.check_fits(Rules(road), label)
    _check_memory(
        f"compose on {label} with {settings.compose_iterations} iterations "
        f"({len(library.primitives)} primitives x {settings.compose_games} games an iteration)",
        settings,
        primitives=len(library.primitives),
        compose=[args.road],
    )
    with _output(args.out, COMPOSITION, args.force) as output:
        compositions = _with_bars(
            args, lambda bars: compose_roads(settings, library, [args.road], jobs=1, progress=bars)
        )
        composition = next(iter(compositions.values()))
        weights = final_weights([composition])
        print(f"final weights on {label} (rows: regions, region 0 first):")
        print(
            weights.pivot(index="region", columns="primitive", values="weight")[composition.names]
            .round(3)
            .to_string()
        )
        values = composition.log.groupby(["region", "iteration"])["game_value"].first().unstack(0)
        print("game value, first and last tenth of the iterations:")
        tenth = max(1, len(values) // 10)
        print(
            pd.DataFrame({"first": values.head(tenth).mean(), "last": values.tail(tenth).mean()})
            .round(4)
            .to_string()
        )
        tables = {"composition.parquet": composition.log, "composites.parquet": weights}
        if composition.nature_log is not None:
            log = composition.nature_log
            last = log[log["iteration"] == log["iteration"].max()]
            print("nature's strategy at the last iteration (rows: regions):")
            print(
                last.pivot(index="region", columns="strategy", values="weight").round(3).to_string()
            )
            tables["composition_nature.parquet"] = log
        _write_tables(output, tables)
    return 0


def _cmd_assess(args: argparse.Namespace) -> int:
    from nature_game.learning.pipeline import (
        ASSESSMENT,
        assess_roads,
        compose_roads,
        exploit_roads,
    )

    settings = _settings(args)
    library = _library(args)
    roads = args.roads or list(scenarios.ASSESSMENT)
    _check_memory(
        f"assess with {settings.assess_seeds} seeds x {len(library.primitives) + 1} policies a "
        f"road, --jobs {args.jobs}",
        settings,
        primitives=len(library.primitives),
        compose=roads,
        assess=roads,
        tasks=len(roads),
        jobs=args.jobs,
    )

    def run(bars):
        compositions = compose_roads(settings, library, roads, jobs=args.jobs, progress=bars)
        assessed = assess_roads(
            settings, library, compositions, roads, jobs=args.jobs, progress=bars
        )
        if not args.exploitability:
            return assessed, None
        exploited = exploit_roads(
            settings,
            library,
            compositions,
            roads,
            budgets=args.exploitability,
            jobs=args.jobs,
            progress=bars,
        )
        return assessed, exploited

    with _output(args.out, ASSESSMENT, args.force) as output:
        assessment, exploitability = _with_bars(args, run)
        table = (
            assessment.groupby(["road", "policy"], sort=False)["deviations_per_step"]
            .mean()
            .unstack()
        )
        print("deviations per step (mean over seeds):")
        print(table.round(3).to_string())
        tables = {"assessment.parquet": assessment}
        if exploitability is not None:
            print("exploitability (rows: roads; columns: policy, budget):")
            print(
                exploitability.pivot_table(
                    index="road", columns=["policy", "budget"], values="exploitability"
                )
                .round(4)
                .to_string()
            )
            tables["exploitability.parquet"] = exploitability
        _write_tables(output, tables)
    return 0


def _cmd_equilibrium(args: argparse.Namespace) -> int:
    import json

    from analysis.equilibrium import nash_equilibria, solve_zero_sum
    from nature_game.base.matrix_game import read_payoffs

    game = read_payoffs(args.payoffs)
    if args.method == "lp":
        if not game.is_zero_sum:
            raise NatureGameError(
                f"{args.payoffs} holds a general-sum game: use --method support_enumeration, "
                "vertex_enumeration or lemke_howson"
            )
        print(json.dumps(solve_zero_sum(game).as_dict()))
    else:
        print(json.dumps([e.as_dict() for e in nash_equilibria(game, args.method)]))
    return 0


def _metagame_drivers(args: argparse.Namespace, road: Road) -> dict:
    names = args.drivers
    library = _library(args) if args.primitives else None
    if names is None:
        names = ["random", "expert", *(library.names if library else [])]
    drivers = {}
    for name in names:
        if library is not None and name in library.primitives:
            drivers[name] = library.primitives[name]
        elif name == "composite":
            if library is None:
                raise NatureGameError("the composite needs --primitives DIR to compose on the road")
            from nature_game.learning.pipeline import compose_roads

            settings = _settings(args)
            composition = next(iter(compose_roads(settings, library, [args.road]).values()))
            drivers[name] = composition.policy(library.primitives, mode=settings.mode)
        else:
            drivers[name] = driver_policy(name, seed=0)
    return drivers


def _cmd_metagame(args: argparse.Namespace) -> int:
    from analysis.equilibrium import solve_zero_sum
    from nature_game.learning.composition import region_rules
    from nature_game.policies.metagame import estimate
    from nature_game.policies.nature import Nature, strategy_set

    road = scenarios.resolve(args.road)
    natures = args.natures or [*CAR_STRATEGIES]
    if args.nature_terrain:
        users = [name for name in natures if name not in CAR_STRATEGIES]
        if users:
            raise NatureGameError(
                f"--nature-terrain pairs the built-in car strategies with terrain strategies; "
                f"{', '.join(users)} is not one (give a nature of your own its terrain itself)"
            )
        makers = strategy_set(natures, args.nature_terrain)
    else:
        makers = {name: functools.partial(nature_policy, name) for name in natures}
    made = {name: make() for name, make in makers.items()}
    # terrain control where a built-in nature changes the terrain
    changes = any(isinstance(p, Nature) and p.terrain.name != "fixed" for p in made.values())
    rules = Rules(road, terrain_control=changes)
    if args.region is not None:
        if not 0 <= args.region < road.n_regions:
            raise NatureGameError(f"--region must be in 0..{road.n_regions - 1} for this road")
        rules = region_rules(rules, args.region)
    drivers = _metagame_drivers(args, road)
    from nature_game.cli import memory

    memory.check(
        memory.PROCESS_BYTES + memory.engine_bytes(rules, len(drivers) * len(made) * args.games),
        f"metagame with {len(drivers)} drivers x {len(made)} natures x {args.games} games",
    )
    game = estimate(
        drivers,
        made,
        rules,
        games=args.games,
        steps=args.steps,
        seed=args.seed,
    )
    where = f"{road.name or args.road}" + (
        f", region {args.region}" if args.region is not None else ""
    )
    print(f"the driver's expected reward per step on {where} (standard errors below):")
    print(game.frame().round(4).to_string())
    if game.standard_errors is not None:
        print(game.frame("standard_errors").round(4).to_string())
    else:
        print("(one game a pair: no standard errors; --games 2 or more for them)")
    equilibrium = solve_zero_sum(game)
    print(f"equilibrium value {equilibrium.value:.4f}")
    print(
        "driver: "
        + ", ".join(
            f"{n} {p:.3f}" for n, p in zip(game.row_names, equilibrium.row, strict=True) if p > 5e-4
        )
    )
    print(
        "nature: "
        + ", ".join(
            f"{n} {p:.3f}" for n, p in zip(game.col_names, equilibrium.col, strict=True) if p > 5e-4
        )
    )
    if args.out:
        written = game.write(args.out)
        print("wrote " + " and ".join(str(p) for p in written))
    return 0


def _cmd_exploit(args: argparse.Namespace) -> int:
    import json

    from nature_game.exact import exploitability

    rules = Rules(scenarios.resolve(args.road))
    driver = driver_policy(args.driver, seed=0)
    found = exploitability(rules, driver, budget=args.budget, gamma=args.gamma)
    print(json.dumps({"road": args.road, "driver": args.driver, **found.as_dict()}, indent=2))
    return 0


def _class_options(parser: argparse.ArgumentParser) -> None:
    """``--budget`` (nature's class) and ``--gamma`` (the value's discount) of the exact game."""
    parser.add_argument(
        "--budget",
        type=_probability,
        default=1.0,
        metavar="P",
        help="nature's class: cars with probability at most P a step, placed where it likes "
        "(default: 1, any legal spawn set at every step)",
    )
    parser.add_argument(
        "--gamma",
        type=_probability,
        default=0.9,
        metavar="G",
        help="the discount of the value (1 - G) E[sum_t G^t r_t] (default: 0.9)",
    )


def _cmd_minimax(args: argparse.Namespace) -> int:
    import json

    from nature_game.exact import minimax

    rules = Rules(scenarios.resolve(args.road))
    game = minimax(rules, budget=args.budget, gamma=args.gamma)
    printed = {"road": args.road, **game.as_dict()}
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        driver = game.observation_driver().save(args.out / "driver.npz")
        nature = game.nature_policy().save(args.out / "nature.npz")
        printed.update(driver=str(driver), nature=str(nature))
    print(json.dumps(printed, indent=2))
    return 0


def _cmd_grow(args: argparse.Namespace) -> int:
    from analysis.reports.document import write_document
    from analysis.reports.growth import growth_blocks
    from nature_game.learning.growth import grow

    library = _library(args)
    signature = library.signature
    # the library's game (its horizon, spawns and rewards) on the road named
    rules = Rules(
        scenarios.resolve(args.road),
        **{key: signature[key] for key in _GAME_KEYS if key in signature},
    )
    growth = grow(
        rules,
        library,
        budget=args.budget,
        gamma=args.gamma,
        epsilon=args.epsilon,
        rounds=args.rounds,
    )
    growth.library.save(args.out)
    growth.table.to_parquet(args.out / "growth.parquet", index=False)
    (args.out / "natures").mkdir(exist_ok=True)
    for name, nature in growth.natures.items():
        nature.save(args.out / "natures" / f"{name}.npz")
    last = growth.table.iloc[-1]
    state = "below" if growth.converged else "not below"
    print(
        f"{args.road}: {len(growth.table)} round(s), {len(growth.library.primitives)} primitives; "
        f"the composite's value {last['value']:.6f}, exploitability {last['exploitability']:.6f} "
        f"({state} epsilon {args.epsilon}; the minimax value {last['minimax']:.6f})"
    )
    write_document(
        args.out,
        growth_blocks(
            str(args.road),
            growth.table,
            growth.paper,
            growth.settings,
            converged=growth.converged,
        ),
    )
    print(f"wrote the grown library, growth.parquet, natures/ and report.html to {args.out}")
    return 0


#: The keys of a library's signature that are :class:`Rules` arguments.
_GAME_KEYS = ("horizon", "max_spawn", "paved_reward", "unpaved_reward", "collision_reward")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nature-game``."""
    parser = OneLineParser(
        prog="nature-game",
        description="Learning hierarchically structured strategies in a game against nature "
        "(Rosman & Ramamoorthy, ICRA 2010).",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    roads = commands.add_parser("roads", help="list the built-in roads, drawn")
    roads.add_argument(
        "roads", nargs="*", metavar="ROAD", help="road names or road files (default: all)"
    )
    roads.set_defaults(run=_cmd_roads)

    play = commands.add_parser("play", help="show an episode of a driver against nature")
    play.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    play.add_argument(
        "--nature",
        required=True,
        metavar="STRATEGY",
        help=f"nature: a car strategy ({', '.join(CAR_STRATEGIES)}), module:Name or an "
        "installed nature, with keyword arguments as in two_cars(p=1.0)",
    )
    play.add_argument(
        "--terrain",
        default="fixed",
        metavar="STRATEGY",
        help=f"nature's terrain strategy: {', '.join(TERRAIN_STRATEGIES)} (default: fixed; "
        "any other turns terrain control on)",
    )
    play.add_argument(
        "--terrain-control",
        action="store_true",
        help="turn terrain control on for a nature of your own that changes the terrain",
    )
    play.add_argument(
        "--driver",
        default="random",
        metavar="POLICY",
        help=f"the driver: {', '.join(DRIVERS)}, or a learned policy's .npz file (default: random)",
    )
    play.add_argument(
        "--steps", type=_positive, default=20, metavar="N", help="steps to play (default: 20)"
    )
    play.add_argument(
        "--seed", type=_seed, default=0, metavar="S", help="the master seed (default: 0)"
    )
    play.add_argument(
        "--p", type=_probability, default=0.5, help="nature's spawn probability (default: 0.5)"
    )
    play.add_argument("--png", type=_png, metavar="FILE", help="write the frames to this PNG image")
    play.add_argument("--columns", type=_positive, default=10, help="frames per line in the image")
    play.set_defaults(run=_cmd_play)

    def common(sub: argparse.ArgumentParser, *, jobs: bool = True) -> None:
        sub.add_argument(
            "--seed", type=_seed, default=0, metavar="N", help="the master seed (default: 0)"
        )
        sub.add_argument("--quick", action="store_true", help="a small run of the same pipeline")
        sub.add_argument(
            "--features",
            default="lanes",
            metavar="MAP",
            help="MWAL's feature map: lanes, terrain or lanes+terrain (default: lanes)",
        )
        sub.add_argument(
            "--nature",
            dest="nature_strategy",
            default="mixture",
            metavar="STRATEGY",
            help=f"nature's car strategy in every stage: {', '.join(CAR_STRATEGIES)} "
            "(default: mixture, the paper's)",
        )
        if jobs:
            sub.add_argument(
                "--jobs",
                type=_positive,
                default=1,
                metavar="N",
                help="processes for the parallel stages (results do not depend on it)",
            )
        sub.add_argument(
            "--solver",
            metavar="SOLVER",
            help="MWAL's inner solver: mc (Monte Carlo control, the paper's; the default) or "
            "exact (value iteration on the exact model, exact feature expectations; also exact "
            "state occupancies for the mixture composite)",
        )
        sub.add_argument("--force", action="store_true", help="replace earlier results in --out")
        sub.add_argument("--no-progress", action="store_true", help="no progress bars")

    def composite(sub: argparse.ArgumentParser) -> None:
        sub.add_argument(
            "--mode",
            metavar="MODE",
            help="the composite's mode: switch (the default) or mixture (the paper's "
            "state-weighted mixture); the assessment drives the other one beside it",
        )
        sub.add_argument(
            "--nature-terrain",
            type=_names,
            metavar="T,...",
            help=f"nature's terrain strategies in the game against nature (composition and "
            f"assessment): {', '.join(TERRAIN_STRATEGIES)}; default fixed (the paper's); "
            "with several, nature picks one at random at each region the driver enters, and "
            "a nature learner mixes every car strategy with every one",
        )
        sub.add_argument(
            "--regions",
            metavar="WHERE",
            help="where composition plays a region's games: in-context (the default; where "
            "it lies on the road, entered as the road before leaves the driver) or isolated "
            "(as a road of its own, which repeats)",
        )

    def learners(sub: argparse.ArgumentParser) -> None:
        sub.add_argument(
            "--traceback",
            action="store_true",
            help="when a learner raises, print its full traceback after the one-line error",
        )
        sub.add_argument(
            "--driver-learner",
            metavar="LEARNER",
            help="composition's learner: a name (see agents.names()) or module:Class "
            "(default: mw, the paper's)",
        )
        sub.add_argument(
            "--nature-learner",
            metavar="LEARNER",
            help="let nature learn too, over --nature-cars with each --nature-terrain "
            "(default: none, nature plays --nature at every step)",
        )
        sub.add_argument(
            "--nature-cars",
            type=_names,
            metavar="C,...",
            help=f"a nature learner's car strategies: {', '.join(CAR_STRATEGIES)}, or a "
            "nature's policy file PATH.npz (minimax --out DIR: DIR/nature.npz) (default: "
            "the paper's three, random_lane,random_paved_lane,two_cars)",
        )

    reproduce = commands.add_parser("reproduce", help="run the paper's whole procedure")
    reproduce.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="the results directory"
    )
    reproduce.add_argument(
        "--primitives", type=Path, metavar="DIR", help="reuse this primitive library"
    )
    reproduce.add_argument(
        "--demonstrations",
        type=Path,
        metavar="FILE",
        help="learn from these demonstrations (Parquet) instead of the expert's",
    )
    composite(reproduce)
    learners(reproduce)
    common(reproduce)
    reproduce.set_defaults(run=_cmd_reproduce)

    train = commands.add_parser("train", help="learn the primitives from the expert (MWAL)")
    train.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="the library directory"
    )
    train.add_argument(
        "--roads", type=_names, metavar="R1,...", help="the basis roads (default: R1..R8)"
    )
    train.add_argument(
        "--demonstrations",
        type=Path,
        metavar="FILE",
        help="learn from these demonstrations (Parquet) instead of the expert's",
    )
    common(train)
    train.set_defaults(run=_cmd_train)

    compose = commands.add_parser("compose", help="compose the primitives on a road (Algorithm 2)")
    compose.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    compose.add_argument(
        "--primitives", type=Path, required=True, metavar="DIR", help="the library"
    )
    compose.add_argument("--out", type=Path, metavar="DIR", help="write the tables here")
    compose.add_argument("--iterations", type=_positive, metavar="T", help="T (default: 1000)")
    composite(compose)
    learners(compose)
    common(compose, jobs=False)
    compose.set_defaults(run=_cmd_compose)

    assess = commands.add_parser("assess", help="assess the primitives and composites on roads")
    assess.add_argument("--primitives", type=Path, required=True, metavar="DIR", help="the library")
    assess.add_argument("--roads", type=_names, metavar="a,...", help="the roads (default: a..k)")
    assess.add_argument(
        "--exploitability",
        type=_probabilities,
        metavar="P,...",
        help="also each policy's exploitability at these budgets (exact; e.g. 0.5,1): the "
        "expert, the primitives and both composites (the switch one bracketed), to "
        "exploitability.parquet",
    )
    assess.add_argument("--out", type=Path, metavar="DIR", help="write the table here")
    assess.add_argument("--steps", type=_positive, metavar="N", help="time steps per road and seed")
    assess.add_argument("--seeds", type=_positive, metavar="N", help="games per road and policy")
    composite(assess)
    common(assess)
    assess.set_defaults(run=_cmd_assess)

    equilibrium = commands.add_parser("equilibrium", help="the equilibrium of a matrix game")
    equilibrium.add_argument(
        "--payoffs",
        type=Path,
        required=True,
        metavar="FILE",
        help="a payoff file (CSV: one line per driver strategy; or .npy/.npz)",
    )
    equilibrium.add_argument(
        "--method",
        default="lp",
        choices=["lp", "support_enumeration", "vertex_enumeration", "lemke_howson"],
        help="lp: the exact zero-sum equilibrium (default); the others through nashpy",
    )
    equilibrium.set_defaults(run=_cmd_equilibrium)

    metagame = commands.add_parser("metagame", help="estimate a road's meta-game")
    metagame.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    metagame.add_argument(
        "--drivers",
        type=_names,
        metavar="D,...",
        help="driver policies: random, expert, R1..R8 and composite (with "
        "--primitives), a .npz policy or module:Name (default: random, expert "
        "and the primitives)",
    )
    metagame.add_argument(
        "--natures",
        type=_names,
        metavar="N,...",
        help=f"nature strategies: {', '.join(CAR_STRATEGIES)} or module:Name, with keyword "
        "arguments as in two_cars(p=1.0) (default: the built-in ones)",
    )
    metagame.add_argument(
        "--nature-terrain",
        type=_names,
        metavar="T,...",
        help=f"pair every nature strategy with every terrain strategy named "
        f"({', '.join(TERRAIN_STRATEGIES)}), each a column CARS+TERRAIN, terrain control on",
    )
    metagame.add_argument("--primitives", type=Path, metavar="DIR", help="a primitive library")
    metagame.add_argument("--region", type=_integer, metavar="K", help="only region K of the road")
    metagame.add_argument(
        "--games", type=_positive, default=256, metavar="N", help="games per pair (default: 256)"
    )
    metagame.add_argument(
        "--steps", type=_positive, default=200, metavar="N", help="steps per game (default: 200)"
    )
    metagame.add_argument(
        "--out",
        type=_csv,
        metavar="FILE",
        help="write the payoffs (CSV) and their standard errors (FILE.se.csv)",
    )
    metagame.add_argument("--seed", type=_seed, default=0, metavar="N", help="the master seed")
    metagame.add_argument("--quick", action="store_true", help="a quick composition (composite)")
    metagame.add_argument("--features", default="lanes", help=argparse.SUPPRESS)
    metagame.add_argument(
        "--nature", dest="nature_strategy", default="mixture", help=argparse.SUPPRESS
    )
    metagame.set_defaults(run=_cmd_metagame)
    exploit = commands.add_parser(
        "exploit", help="a driver's exploitability: nature's exact best response against it"
    )
    exploit.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    exploit.add_argument(
        "--budget",
        type=_probability,
        default=1.0,
        metavar="P",
        help="nature's class: cars with probability at most P a step, placed where it likes "
        "(default: 1, any legal spawn set at every step); the reference is the paper's "
        "mixture with p = P",
    )
    exploit.add_argument(
        "--gamma",
        type=_probability,
        default=0.9,
        metavar="G",
        help="the discount of the value (1 - G) E[sum_t G^t r_t] (default: 0.9)",
    )
    exploit.add_argument(
        "--driver",
        required=True,
        metavar="POLICY",
        help=f"the driver: {', '.join(DRIVERS)}, or a learned policy's .npz file",
    )
    exploit.set_defaults(run=_cmd_exploit)
    minimax = commands.add_parser(
        "minimax", help="the game's exact value: the minimax driver against the worst nature"
    )
    minimax.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    _class_options(minimax)
    minimax.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="write the minimax driver (DIR/driver.npz, a policy file) and the worst-case "
        "nature (DIR/nature.npz)",
    )
    minimax.set_defaults(run=_cmd_minimax)
    grow = commands.add_parser(
        "grow", help="grow a primitive library by the double oracle until nothing exploits it"
    )
    grow.add_argument("road", metavar="ROAD", help="a built-in road name or a road file")
    grow.add_argument("--primitives", type=Path, required=True, metavar="DIR", help="the library")
    grow.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="where the grown library goes"
    )
    grow.add_argument(
        "--epsilon",
        type=float,
        default=1e-3,
        metavar="E",
        help="stop once the composite is within E of the minimax value (default: 0.001)",
    )
    grow.add_argument(
        "--rounds", type=_positive, default=10, metavar="K", help="the most rounds (default: 10)"
    )
    _class_options(grow)
    grow.set_defaults(run=_cmd_grow)
    claims = commands.add_parser("claims", help="judge the paper's claims over seeds and roads")
    claims_command.add_arguments(claims)
    composite(claims)
    common(claims)
    claims.set_defaults(run=lambda args: claims_command.run(args, _settings(args), _check_memory))
    add_learning_commands(commands, _positive)
    return parser


def _interrupted(err: BaseException) -> bool:
    """Whether ``err`` is Ctrl-C: ``KeyboardInterrupt``, or numba's ``SystemError`` around one."""
    return isinstance(err, KeyboardInterrupt) or (
        isinstance(err, SystemError) and isinstance(err.__cause__, KeyboardInterrupt)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``nature-game`` with ``argv`` (default: the command line); return the exit status.

    Bad input is one line on standard error and status 2; Ctrl-C (SIGINT) is one
    line and status 130 (128 + SIGINT, as a shell reports it), whatever the command:
    a command's results are written only once it has finished, and its worker
    processes ignore the signal and are ended here (:mod:`nature_game.base.workers`).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except NatureGameError as err:
        full = getattr(args, "traceback", False)
        details = getattr(err, "details", "")  # a learner's own traceback (agents.LearnerError)
        offer = details and hasattr(args, "traceback") and not full
        hint = " (--traceback prints its traceback)" if offer else ""
        print(f"nature-game: error: {err}{hint}", file=sys.stderr)
        if full:
            print(details or "".join(traceback.format_exception(err)), end="", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written
        print(f"nature-game: error: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as err:
        if not _interrupted(err):
            raise
        print(f"\nnature-game: interrupted: {args.command} stopped", file=sys.stderr)
        return 130
