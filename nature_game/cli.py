"""The ``nature-game`` command.

Subcommands:

* ``nature-game roads [ROAD ...]`` lists the built-in roads (or the named roads
  and road files), drawn;
* ``nature-game play ROAD --nature STRATEGY [--steps N] [--seed S] [--png FILE]``
  shows an episode of a driver against a nature strategy as text, and writes
  its frames as one image where asked.

Bad input (an unknown road or strategy, a malformed road file) ends the
command with a one-line error and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import scenarios
from nature_game import render
from nature_game.errors import NatureGameError
from nature_game.multilane import env as make_env
from nature_game.nature import CAR_STRATEGIES, TERRAIN_STRATEGIES, nature_policy
from nature_game.road import Road
from nature_game.rollout import DRIVERS, driver_policy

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
        terrain_control=args.terrain != "fixed",
        max_steps=args.steps,
        render_mode="ansi",
    )
    rules = env.unwrapped.rules
    engine = env.unwrapped.engine
    # the seeding of nature_game.rollout: start lane, nature, driver
    start, nature_seed, driver_seed = np.random.SeedSequence(args.seed).spawn(3)
    nature = nature_policy(args.nature, terrain=args.terrain, p=args.p, seed=nature_seed).bind(
        rules
    )
    driver = driver_policy(args.driver, seed=driver_seed).bind(rules)
    env.reset(seed=start)
    frames = [render.image(engine)]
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


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, not {value}")
    return value


def _probability(text: str) -> float:
    value = float(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], not {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nature-game``."""
    parser = argparse.ArgumentParser(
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
        help=f"nature's car strategy: {', '.join(CAR_STRATEGIES)}",
    )
    play.add_argument(
        "--terrain",
        default="fixed",
        metavar="STRATEGY",
        help=f"nature's terrain strategy: {', '.join(TERRAIN_STRATEGIES)} (default: fixed; "
        "any other turns terrain control on)",
    )
    play.add_argument(
        "--driver",
        default="random",
        metavar="POLICY",
        help=f"the driver: {', '.join(DRIVERS)} (default: random)",
    )
    play.add_argument(
        "--steps", type=_positive, default=20, metavar="N", help="steps to play (default: 20)"
    )
    play.add_argument(
        "--seed", type=int, default=0, metavar="S", help="the master seed (default: 0)"
    )
    play.add_argument(
        "--p", type=_probability, default=0.5, help="nature's spawn probability (default: 0.5)"
    )
    play.add_argument("--png", type=Path, metavar="FILE", help="write the frames to this PNG image")
    play.add_argument("--columns", type=_positive, default=10, help="frames per line in the image")
    play.set_defaults(run=_cmd_play)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``nature-game`` with ``argv`` (default: the command line); return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except NatureGameError as err:
        print(f"nature-game: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written
        print(f"nature-game: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
