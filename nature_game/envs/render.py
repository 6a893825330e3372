"""Drawings of a game: the road ahead of the driver, the cars and the driver.

Both drawings show the driver's row and the ``H`` rows ahead of it (all that
the rules let matter), the farthest row at the top, as the paper draws its
roads. In text, ``#`` is paved, ``.`` unpaved (a digit for in-between
navigability), ``X`` a car and ``^`` the driver; in the image, paved cells are
grey, unpaved ones green, cars red and the driver blue.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium
import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.game.engine import Engine, Step
from nature_game.game.road import cell_symbol

__all__ = ["RENDER_MODES", "filmstrip", "image", "show", "status", "text"]

#: The render modes of both environments.
RENDER_MODES = ("human", "ansi", "rgb_array")

_CAR, _DRIVER = "X", "^"
_PAVED_RGB = np.array([200, 200, 200], dtype=np.float64)
_UNPAVED_RGB = np.array([80, 140, 60], dtype=np.float64)
_CAR_RGB = np.array([210, 40, 40], dtype=np.uint8)
_DRIVER_RGB = np.array([40, 80, 220], dtype=np.uint8)
_GRID_RGB = np.array([40, 40, 40], dtype=np.uint8)
_BACKGROUND = 255


def _window(engine: Engine, game: int) -> tuple[list[int], int, int, np.ndarray, np.ndarray]:
    """Rows shown (farthest first), the driver's row and lane, distances and terrain."""
    rules = engine.rules
    row = int(engine.row[game])
    lane = int(engine.lane[game])
    rows = [(row + ahead) % rules.road.length for ahead in range(rules.horizon, -1, -1)]
    return rows, row, lane, engine.distance[game], engine.navigability[game]


def status(step: Step, steps: int, game: int = 0) -> str:
    """A one-line account of a step: its number, reward, events and new cars."""
    events = [
        name
        for name, hit in (
            ("off the road", step.deviation[game]),
            ("collision", step.collision[game]),
        )
        if hit
    ]
    spawned = step.spawned_lanes(game)
    return (
        f"step {steps}: reward {float(step.reward[game]):g}"
        + (f" ({', '.join(events)})" if events else "")
        + (f"; new cars in lanes {spawned}" if spawned else "")
    )


def text(engine: Engine, game: int = 0, *, status: str | None = None) -> str:
    """The road ahead of the driver in game ``game``, as lines of text.

    Args:
        engine: the engine whose state to draw.
        game: which of its games.
        status: a line to print under the drawing.
    """
    rows, row, lane, distance, terrain = _window(engine, game)
    horizon = engine.rules.horizon
    lines = []
    for ahead, road_row in zip(range(horizon, -1, -1), rows, strict=True):
        cells = [cell_symbol(v) for v in terrain[road_row]]
        for car_lane in np.flatnonzero(distance == ahead):
            cells[car_lane] = _CAR
        if ahead == 0:
            cells[lane] = _DRIVER
        lines.append(f"{road_row:>4} {''.join(cells)}")
    lines.append(f"     {_DRIVER} driver in lane {lane}, row {row};  {_CAR} car")
    if status:
        lines.append(status)
    return "\n".join(lines) + "\n"


def image(engine: Engine, game: int = 0, *, cell: int = 24) -> np.ndarray:
    """The road ahead of the driver in game ``game``, as an RGB image.

    Returns:
        uint8 array of shape ``((H + 1) * cell, W * cell, 3)``.
    """
    rows, _, lane, distance, terrain = _window(engine, game)
    horizon = engine.rules.horizon
    nav = terrain[rows][..., None]  # (H + 1, W, 1), farthest row first
    colours = (nav * _PAVED_RGB + (1 - nav) * _UNPAVED_RGB).round().astype(np.uint8)
    img = np.repeat(np.repeat(colours, cell, axis=0), cell, axis=1)
    inset = max(1, cell // 5)

    def fill(top_row: int, col: int, rgb: np.ndarray) -> None:
        y, x = top_row * cell, col * cell
        img[y + inset : y + cell - inset, x + inset : x + cell - inset] = rgb

    for car_lane in np.flatnonzero(distance <= horizon):
        fill(horizon - int(distance[car_lane]), int(car_lane), _CAR_RGB)
    fill(horizon, lane, _DRIVER_RGB)
    img[::cell, :] = _GRID_RGB
    img[:, ::cell] = _GRID_RGB
    return img


def filmstrip(frames: Sequence[np.ndarray], *, columns: int = 10, gap: int = 6) -> np.ndarray:
    """Frames of equal size laid out left to right, ``columns`` per line, on white.

    Returns:
        uint8 array ``(H, W, 3)`` holding every frame.
    """
    if not frames:
        raise ValueError("a filmstrip needs at least one frame")
    height, width, _ = frames[0].shape
    columns = min(columns, len(frames))
    lines = -(-len(frames) // columns)
    sheet = np.full(
        (lines * (height + gap) + gap, columns * (width + gap) + gap, 3),
        _BACKGROUND,
        dtype=np.uint8,
    )
    for k, frame in enumerate(frames):
        if frame.shape != (height, width, 3):
            raise ValueError(f"frame {k} has shape {frame.shape}, not {(height, width, 3)}")
        y = gap + (k // columns) * (height + gap)
        x = gap + (k % columns) * (width + gap)
        sheet[y : y + height, x : x + width] = frame
    return sheet


def show(engine: Engine, mode: str | None, last: Step | None) -> str | np.ndarray | None:
    """Render game 0 of ``engine`` the way an environment's ``render()`` does in ``mode``.

    ``"ansi"`` returns the text (with a status line about ``last``, the step
    that led here, or "start"), ``"human"`` prints it and returns ``None``,
    ``"rgb_array"`` returns the image; ``None`` warns (no mode was chosen).
    """
    if mode is None:
        gymnasium.logger.warn("You are calling render method without specifying any render mode.")
        return None
    if mode == "rgb_array":
        return image(engine)
    drawing = text(engine, status="start" if last is None else status(last, engine.steps))
    if mode == "human":
        print(drawing)
        return None
    return drawing


def check_mode(mode: str | None) -> str | None:
    """``mode`` if it is one of :data:`RENDER_MODES` or ``None``; else a clear error."""
    if mode is not None and mode not in RENDER_MODES:
        raise ParameterError(
            f"render_mode must be one of {list(RENDER_MODES)} or None, not {mode!r}"
        )
    return mode
