"""The ``nature-game`` commands for learners: ``tournament``, ``selfplay`` and ``report``.

* ``nature-game tournament --out DIR [--payoffs A.csv | --road NAME [--exact | --metagame
  estimate|exact|auto]] [--drivers L,...] [--natures L,...] [--iterations T] [--seeds N]
  [--jobs N] [--scheduler ADDR] [--resume]``
  plays every driver entrant against every nature entrant
  (:mod:`analysis.tournaments.spec`), streams the matches to ``DIR``
  (:mod:`analysis.tournaments.store`), prints the leaderboard and writes the
  report;
* ``nature-game selfplay --out DIR [--payoffs A.csv | --road NAME] --driver L --nature L``
  is one match, logged finely, in the same layout;
* ``nature-game report DIR`` writes ``DIR/report.html`` and ``DIR/report.md`` for a
  tournament, a self-play run or a reproduce run.

Ctrl-C stops a tournament with its finished matches saved, and exit status 130.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from nature_game.base.errors import NatureGameError
from nature_game.cli import types as cli_types

__all__ = ["add_commands"]


def add_commands(commands, positive: Callable[[str], int]) -> None:
    """Add ``tournament``, ``selfplay`` and ``report`` to the ``nature-game`` subcommands."""
    tournament = commands.add_parser(
        "tournament", help="every driver learner against every nature learner"
    )
    _scenario_options(tournament, positive)
    tournament.add_argument(
        "--drivers",
        metavar="L,...",
        help="the driver entrants: learners (hedge, hedge(eta=0.1), module:Class) or the "
        "game's driver strategies (default: eight learners, "
        "analysis.tournaments.spec.DEFAULT_LEARNERS)",
    )
    tournament.add_argument(
        "--natures",
        metavar="L,...",
        help="the nature entrants: learners or the game's nature strategies, e.g. two_cars "
        "(default: the same eight learners)",
    )
    tournament.add_argument(
        "--iterations", type=positive, default=1000, metavar="T", help="rounds per match (1000)"
    )
    tournament.add_argument(
        "--seeds", type=positive, default=3, metavar="N", help="repetitions of every pairing (3)"
    )
    tournament.add_argument(
        "--log-every", type=positive, metavar="N", help="log every N rounds (default: T / 100)"
    )
    tournament.add_argument(
        "--batch",
        type=positive,
        metavar="N",
        help="at most N matches of a scenario played at once, vectorised "
        "(analysis.tournaments.spec.DEFAULT_BATCH, 1024; 1: one by one)",
    )
    tournament.add_argument(
        "--budget",
        type=cli_types.probability,
        metavar="P",
        help="nature's class in the leaderboard's exploitability of the driver entrants: "
        "cars with probability at most P a step (default 0.5, the paper's p)",
    )
    tournament.add_argument(
        "--jobs", type=positive, default=1, metavar="N", help="local processes (1)"
    )
    cli_types.add_scheduler_options(tournament, "play")
    tournament.add_argument(
        "--resume", action="store_true", help="finish the tournament begun in --out"
    )
    tournament.add_argument(
        "--force", action="store_true", help="replace another tournament in --out"
    )
    tournament.add_argument("--no-report", action="store_true", help="do not write the report")
    tournament.add_argument("--no-progress", action="store_true", help="no progress bar")
    tournament.set_defaults(run=_cmd_tournament)

    selfplay = commands.add_parser("selfplay", help="one match of a driver and a nature learner")
    _scenario_options(selfplay, positive)
    selfplay.add_argument("--driver", required=True, metavar="L", help="the driver's learner")
    selfplay.add_argument("--nature", required=True, metavar="L", help="nature's learner")
    selfplay.add_argument(
        "--iterations", type=positive, default=1000, metavar="T", help="rounds (1000)"
    )
    selfplay.add_argument(
        "--log-every", type=positive, metavar="N", help="log every N rounds (default: T / 500)"
    )
    selfplay.add_argument("--force", action="store_true", help="replace a run in --out")
    selfplay.set_defaults(run=_cmd_selfplay)

    report = commands.add_parser(
        "report", help="write the report of a results directory (tournament, self-play, run)"
    )
    report.add_argument("directory", type=Path, metavar="DIR", help="the results directory")
    report.set_defaults(run=_cmd_report)


def _scenario_options(sub: argparse.ArgumentParser, positive: Callable[[str], int]) -> None:
    sub.add_argument("--out", type=Path, required=True, metavar="DIR", help="the results directory")
    where = sub.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--payoffs",
        type=Path,
        action="append",
        metavar="FILE",
        help="a payoff file (CSV, .npy, .npz); give it again for more scenarios",
    )
    where.add_argument(
        "--road",
        metavar="NAME,...",
        help="roads (built-in names or road files): play their meta-game",
    )
    sub.add_argument(
        "--primitives",
        type=Path,
        metavar="DIR",
        help="roads: a primitive library, whose primitives join the drivers random and expert",
    )
    sub.add_argument(
        "--in-env",
        action="store_true",
        help="roads: play every round in the environment, its payoffs that round's episodes",
    )
    method = sub.add_mutually_exclusive_group()
    method.add_argument(
        "--metagame",
        choices=["estimate", "exact", "auto"],
        help="roads: estimate the meta-game by rollouts (the default), compute it exactly on "
        "the MDP of nature_game.exact (an error if a model is too big), or exact when it fits",
    )
    method.add_argument(
        "--exact",
        dest="metagame",
        action="store_const",
        const="exact",
        help="roads: the same as --metagame exact",
    )
    sub.add_argument(
        "--games",
        type=positive,
        default=256,
        metavar="N",
        help="roads: games per pair estimating the meta-game (256; unused when exact)",
    )
    sub.add_argument(
        "--steps", type=positive, default=200, metavar="N", help="roads: steps per game (200)"
    )
    sub.add_argument(
        "--feedback",
        choices=["expected", "sampled"],
        default="expected",
        help="full-information feedback against the opponent's mix or its drawn action",
    )
    sub.add_argument(
        "--seed", type=cli_types.seed, default=0, metavar="S", help="the master seed (0)"
    )
    sub.add_argument(
        "--traceback",
        action="store_true",
        help="when a learner raises, print its full traceback after the one-line error",
    )


def _scenarios(args: argparse.Namespace) -> tuple:
    from analysis.tournaments.spec import GameSource

    if args.payoffs:
        if args.primitives or args.in_env or args.metagame:
            raise NatureGameError(
                "--primitives, --in-env, --metagame and --exact go with --road, not --payoffs"
            )
        return tuple(GameSource("payoffs", str(path)) for path in args.payoffs)
    kind = "env" if args.in_env else "metagame"
    primitives = str(args.primitives) if args.primitives else None
    roads = [road.strip() for road in args.road.split(",") if road.strip()]
    if not roads:
        raise NatureGameError(f"--road {args.road!r} names no road")
    return tuple(
        GameSource(
            kind,
            road,
            primitives=primitives,
            games=args.games,
            steps=args.steps,
            metagame=args.metagame,
        )
        for road in roads
    )


class _Bar:
    """A tqdm progress bar over matches, on standard error."""

    def __init__(self, enabled: bool, what: str) -> None:
        self.enabled, self.what, self.bar = enabled, what, None
        self.done = self.total = 0

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = done, total
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, desc=self.what, unit="match")
        self.bar.n = done
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class _Interrupts:
    """Ctrl-C during a tournament, acted on when the unit in progress is saved.

    Python raises ``KeyboardInterrupt`` wherever the main thread is when the
    signal lands, and inside a compiled kernel's call numba then reports a
    ``SystemError``, not the interrupt (``agents.kernels``). So the first Ctrl-C
    only asks to stop: the tournament stops at the next finished unit, which is
    saved. A second one stops at once (the finished units are saved either way).
    """

    def __init__(self) -> None:
        self.asked = False
        self.previous = None

    def __enter__(self) -> _Interrupts:
        if threading.current_thread() is threading.main_thread():  # signals need the main one
            self.previous = signal.signal(signal.SIGINT, self._ask)
        return self

    def __exit__(self, *exc) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)

    def _ask(self, signum, frame) -> None:
        if self.asked:
            raise KeyboardInterrupt
        self.asked = True
        print("\nstopping once the unit in progress is saved (Ctrl-C again: now)", file=sys.stderr)

    def check(self) -> None:
        if self.asked:
            raise KeyboardInterrupt


#: A match's rows besides its log: the plan, the summary, its learners while it plays
#: (measured: about 900 bytes a match).
_MATCH_BYTES = 1000


def _log_bytes(strategies: int, width: int) -> int:
    """The bytes of one logged round of one match: its log and strategy rows, kept to the end.

    A row of ``log`` (eight columns with the labels) and one of ``strategies`` per
    strategy of either side (six columns), each twice (the unit's frame, and the
    joined table at the end), and the arrays the round is logged from (measured on a
    3x3 game: 580 bytes a logged round; this gives 732).
    """
    return 2 * (37 * strategies + 80) + 8 * (4 + 4 * width)


def _check_memory(tournament, jobs: int) -> None:
    """Refuse a tournament needing more memory than the machine has (:mod:`nature_game.cli.memory`).

    Its processes (the command's, and one per unit played at once with ``--jobs``),
    each road's estimated meta-game (its games at once on the engine), the rounds of
    play in the environment a unit draws (``T x m x n`` payoffs per repetition, and
    the learners' scaled copies), and every match's rows, kept until the tables are
    joined: a match's own, and those of every logged round (``T / log_every`` rounds).
    """
    import math

    from nature_game.base.matrix_game import read_payoffs
    from nature_game.cli import memory
    from nature_game.policies.nature import CAR_STRATEGIES

    iterations, every = tournament.iterations, tournament.log_every
    logged = iterations // every + (iterations % every > 0)
    pairings = len(tournament.drivers) * len(tournament.natures)
    matches = tournament.seeds * pairings  # a scenario's
    units = len(tournament.scenarios) * math.ceil(matches / tournament.batch)
    workers = min(jobs, units) if jobs > 1 else 0
    rows = prepare = unit = 0
    games = []
    for scenario in tournament.scenarios:
        if scenario.kind == "payoffs":
            m, n = read_payoffs(scenario.source).shape
        else:
            rules = scenario.rules()
            m = 2 + (len(_library_names(scenario.primitives)) if scenario.primitives else 0)
            n = len(CAR_STRATEGIES) + len(tournament.nature_policies())  # and per-step entrants
            if scenario.metagame != "exact":
                prepare = max(prepare, memory.engine_bytes(rules, m * n * scenario.games))
                games.append(scenario.games)
        rows += matches * (_MATCH_BYTES + logged * _log_bytes(m + n, max(m, n)))
        if scenario.kind == "env":
            repetitions = min(tournament.seeds, math.ceil(tournament.batch / pairings) + 1)
            unit = max(unit, repetitions * iterations * 8 * (3 * m * n + 2 * max(m, n) ** 2))
    need = memory.PROCESS_BYTES * (1 + workers) + prepare + rows + unit * max(1, workers)
    sizes = [
        f"{len(tournament.scenarios)} scenario(s) x {tournament.seeds} seeds x {pairings} "
        f"pairings, {iterations} iterations logged {logged} times"
    ]
    if games:
        sizes.append(f"meta-games of {max(games)} games a pair")
    if workers:
        sizes.append(f"{workers} worker processes (--jobs {jobs})")
    memory.check(need, f"the {tournament.kind} ({'; '.join(sizes)})")


def _library_names(directory: str) -> list[str]:
    from nature_game.learning.primitives import load_library

    return load_library(directory).names


def _play(args: argparse.Namespace, tournament, bar: _Bar, **options) -> int:
    from analysis.tournaments.store import TournamentStore
    from nature_game.base import rundir

    _check_memory(tournament, options.get("jobs", 1))  # before any plan of the run is made
    check = {name: options.get(name, False) for name in ("resume", "force")}
    TournamentStore.check(args.out, tournament, **check)  # refused before the lock writes
    with rundir.locked(args.out):  # the report too is written under the run's lock
        return _play_and_report(args, tournament, bar, **options)


def _play_and_report(args: argparse.Namespace, tournament, bar: _Bar, **options) -> int:
    from analysis.tournaments.run import run_tournament

    def progress(done: int, total: int) -> None:
        bar(done, total)
        interrupts.check()

    try:
        with _Interrupts() as interrupts:
            result = run_tournament(tournament, args.out, progress=progress, **options)
    except (KeyboardInterrupt, SystemError) as err:
        if isinstance(err, SystemError) and not isinstance(err.__cause__, KeyboardInterrupt):
            raise
        bar.close()
        print(
            f"\ninterrupted: {bar.done} of {bar.total} matches are saved in {args.out}; run the "
            "same command with --resume to finish",
            file=sys.stderr,
        )
        return 130
    finally:
        bar.close()
    board = result.leaderboard
    for (scenario, role), rows in board.groupby(["scenario", "role"], sort=False):
        print(f"{scenario}, {role}s (mean payoff, 95% CI over seeds):")
        shown = rows[["rank", "learner", "score", "ci_low", "ci_high", "regret", "nash_conv"]]
        print(shown.round(4).to_string(index=False))
    if not getattr(args, "no_report", False):
        from analysis.reports.reproduce import write_report

        print(f"wrote {args.out} (open {write_report(args.out)})")
    else:
        print(f"wrote {args.out}")
    return 0


def _entrants(text: str | None, default: tuple[str, ...]) -> tuple[str, ...]:
    from analysis.tournaments.spec import parse_entrants

    return default if text is None else tuple(parse_entrants(text))


def _cmd_tournament(args: argparse.Namespace) -> int:
    from analysis.tournaments.spec import (
        DEFAULT_BATCH,
        DEFAULT_BUDGET,
        DEFAULT_LEARNERS,
        Tournament,
    )

    tournament = Tournament(
        drivers=_entrants(args.drivers, DEFAULT_LEARNERS),
        natures=_entrants(args.natures, DEFAULT_LEARNERS),
        scenarios=_scenarios(args),
        iterations=args.iterations,
        seeds=args.seeds,
        seed=args.seed,
        payoffs=args.feedback,
        log_every=args.log_every,
        batch=args.batch or DEFAULT_BATCH,
        budget=DEFAULT_BUDGET if args.budget is None else args.budget,
    )
    bar = _Bar(not args.no_progress, "tournament")
    return _play(
        args,
        tournament,
        bar,
        jobs=args.jobs,
        scheduler=args.scheduler,
        **({"connect_timeout": args.scheduler_timeout} if args.scheduler_timeout else {}),
        resume=args.resume,
        force=args.force,
    )


def _cmd_selfplay(args: argparse.Namespace) -> int:
    from analysis.tournaments.spec import Tournament

    scenarios = _scenarios(args)
    if len(scenarios) != 1:
        raise NatureGameError("self-play is one match: give one payoff file or one road")
    tournament = Tournament(
        drivers=(args.driver,),
        natures=(args.nature,),
        scenarios=scenarios,
        iterations=args.iterations,
        seeds=1,
        seed=args.seed,
        payoffs=args.feedback,
        log_every=args.log_every or max(1, args.iterations // 500),
        kind="self-play",
    )
    return _play(args, tournament, _Bar(False, "self-play"), force=args.force)


def _cmd_report(args: argparse.Namespace) -> int:
    from analysis.reports.reproduce import _RUN_FILE, TABLES, write_report
    from analysis.tournaments.store import MANIFEST
    from nature_game.base import rundir

    directory = args.directory
    if not directory.is_dir():
        write_report(directory)  # refuses it, in its words
    markers = (MANIFEST, _RUN_FILE, *(spec[0] for spec in TABLES.values()))
    if not any((directory / name).is_file() for name in markers):
        raise NatureGameError(
            f"{directory} holds no nature-game run (neither a reproduce run nor a tournament: "
            f"none of {', '.join(markers)}); nothing was written"
        )
    with rundir.locked(directory):
        written = write_report(directory)
        rundir.claim(directory, ("report.html", "report.md", "figures"))
    print(f"wrote {written}")
    return 0
