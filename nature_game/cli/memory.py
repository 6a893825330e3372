"""The memory a run will need, estimated from its sizes before it starts, and the refusal past it.

``--games 100000000`` or ``--iterations 1e9`` would grow a run's memory until the
machine runs out, after minutes of work. So each command that takes such a size
estimates the run's peak resident memory first, from what the code allocates,
and refuses, with the estimate, one that needs more than the machine has
available (:func:`available`: ``MemAvailable`` of ``/proc/meminfo``, else
``os.sysconf``). The terms, each checked against the peak resident memory
measured at two sizes (``docs/command_line.md``, "Memory"):

* a **process**: :data:`PROCESS_BYTES`, the interpreter with numpy, pandas,
  numba and the compiled kernels loaded (measured 230 to 280 MiB), for the
  command and for each worker of ``--jobs``;
* a **batch of games** on the engine (:func:`engine_bytes`): per game, the state
  (row, lane and ``W`` distances), both players' observations (``2 + W`` each),
  the step's outputs (``W + 5``), the players' draws, groups and accumulators:
  about ``3 W + 22`` eight-byte words, and nature's action mask, a byte per lane
  set ``S``, twice (the mask and its share per policy), or ten bytes when the road
  has too many lanes for the mask's table and it is computed in int64; under terrain
  control also each game's terrain (``L x W`` floats) and up to two copies of it (the
  composition's fork at a region's entry). Measured on
  the meta-game estimate: 210, 305, 486 and 1,797 bytes a game for roads of 2, 5,
  10 and 16 lanes; the estimate is 232, 328, 528 and 1,930;
* **logged rows**: a composition's log, a row per region, iteration and primitive
  (:data:`COMPOSITION_ROW_BYTES`), and a tournament's logs (``nature_game.cli.learning``);
* **frames** of ``play --png`` (:func:`frames_bytes`): each frame, its place on the
  sheet and the RGBA copy the PNG encoder makes.

A size that only makes a run longer (the steps of a game, the iterations of a
tournament logged every ``T / 100`` rounds) costs no memory and is not refused.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules

__all__ = [
    "COMPOSITION_ROW_BYTES",
    "PROCESS_BYTES",
    "MemoryRefusal",
    "available",
    "check",
    "composition_bytes",
    "describe",
    "engine_bytes",
    "frames_bytes",
]

MiB = 1 << 20
#: A nature-game process with its modules loaded (measured: 230-280 MiB resident).
PROCESS_BYTES = 300 * MiB
#: A row of a composition's log (six columns, two of them Python strings), and its copy
#: when the regions' logs are joined.
COMPOSITION_ROW_BYTES = 200
#: The most lane-set masks the engine tabulates (``nature_game.game.engine``): ``2**W * S``.
_MASK_TABLE = 1 << 22
#: Bytes per pixel of ``play --png``: the frame, the sheet, and the encoder's RGBA copy.
_FRAME_PIXEL_BYTES = 3 + 3 + 4


class MemoryRefusal(ParameterError):
    """A run that would need more memory than the machine has available."""


def available() -> int | None:
    """The memory the machine has available now, in bytes (None when it cannot say).

    ``MemAvailable`` of ``/proc/meminfo`` (Linux: free memory plus what the page
    cache can give back), else the free physical pages of ``os.sysconf``.
    """
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def engine_bytes(rules: Rules, games: int) -> int:
    """The peak bytes of ``games`` games played at once on the engine (see the module docstring)."""
    lanes, sets = rules.lanes, rules.n_lane_sets
    mask = 2 * sets if (1 << lanes) * sets <= _MASK_TABLE else 10 * sets
    # under terrain control each game's terrain, and up to two copies of it (a fork's)
    terrain = 3 * 8 * rules.road.length * lanes if rules.terrain_control else 0
    return games * (8 * (3 * lanes + 22) + mask + terrain)


def composition_bytes(
    rules: Rules, *, iterations: int, primitives: int, natures: int, games: int, learns: bool
) -> tuple[int, int]:
    """The bytes of Algorithm 2 on the road of ``rules`` (``composition.compose_road``).

    Returns:
        ``(peak, kept)``: while it runs, a region at a time, all ``iterations * primitives
        * natures * games`` payoff games of the region at once, and its log; what is kept
        once it is done, the log: a row per region, iteration and primitive (and nature
        strategy, when nature ``learns``).
    """
    batch = engine_bytes(rules, iterations * primitives * natures * games)
    rows = rules.road.n_regions * iterations * (primitives + (natures if learns else 0))
    return batch + rows * COMPOSITION_ROW_BYTES, rows * COMPOSITION_ROW_BYTES


def frames_bytes(rules: Rules, frames: int, *, cell: int = 24) -> int:
    """The peak bytes of ``frames`` frames of :func:`~nature_game.envs.render.image` in a PNG."""
    pixels = (rules.horizon + 1) * cell * rules.lanes * cell
    return frames * pixels * _FRAME_PIXEL_BYTES


def describe(nbytes: float) -> str:
    """``nbytes`` in words: ``"1.2 GiB"``, ``"340 MiB"``."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", MiB)):
        if nbytes >= size:
            return f"{nbytes / size:.3g} {unit}"
    return f"{math.ceil(nbytes / 1024)} KiB"


def check(nbytes: int, what: str, *, free: int | None = None) -> None:
    """Refuse a run that needs ``nbytes`` when the machine has less available.

    Args:
        nbytes: the run's estimated peak (its processes included).
        what: the run and the sizes that make it so big, for the message.
        free: the memory available (default: :func:`available`; when that cannot
            say either, nothing is refused).

    Raises:
        MemoryRefusal: with the estimate and what is available; nothing has started.
    """
    free = available() if free is None else free
    if free is not None and nbytes > free:
        raise MemoryRefusal(
            f"{what} needs about {describe(nbytes)} of memory, more than the "
            f"{describe(free)} this machine has available: ask for less"
        )
