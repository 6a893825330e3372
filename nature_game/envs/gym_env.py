"""A Gymnasium view of the game: the driver alone, against a fixed nature policy.

For single-agent RL libraries. Each step, nature's policy acts first (from
its own generator) and then the driver's action is applied, on the same
engine as the PettingZoo environment. Spaces, rewards and infos are the
driver's ones of :mod:`nature_game.envs.multilane`.

``reset(seed=s)`` seeds both the start lane and nature's policy, from
``numpy.random.SeedSequence(s).spawn(2)``; ``reset()`` without a seed goes
on with the generators as they are.

Example:
    >>> from nature_game import DriverEnv
    >>> env = DriverEnv(road="R3", nature="mixture")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(1)
    >>> sorted(info)
    ['collision', 'deviation', 'lane', 'row']
"""

from __future__ import annotations

from os import PathLike
from typing import Any, ClassVar

import gymnasium
import numpy as np

from nature_game.envs import render
from nature_game.envs.multilane import raw_env
from nature_game.game.engine import Step
from nature_game.game.road import Road
from nature_game.policies.policy import NATURE, Policy
from nature_game.policies.rollout import resolve_policy

__all__ = ["DriverEnv"]


class DriverEnv(gymnasium.Env):
    """The driver's single-agent view against ``nature`` (see the module docstring).

    Args:
        road: a ``Road``, a built-in road name or a road file.
        nature: nature's policy, or the name of a built-in strategy.
        render_mode: ``"ansi"``, ``"rgb_array"``, ``"human"`` or ``None``.
        **options: the other options of :class:`~nature_game.envs.multilane.raw_env`
            (``horizon``, ``max_spawn``, the rewards, ``terrain_control``,
            ``start_row``, ``max_steps``).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": list(render.RENDER_MODES),
        "render_fps": 4,
    }

    def __init__(
        self,
        road: Road | str | PathLike[str] = "R1",
        nature: Policy | str = "mixture",
        *,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        # the AEC environment validates the options and builds the spaces
        aec = raw_env(road, **options)
        self.rules = aec.rules
        self.start_row = aec.start_row
        self.engine = aec.engine
        self.observation_space = aec.observation_space("driver_0")
        self.action_space = aec.action_space("driver_0")
        self.nature = resolve_policy(nature, NATURE).bind(self.rules)
        self.render_mode = render.check_mode(render_mode)
        self._last_step: Step | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` seeds the start lane and nature's policy."""
        super().reset(seed=seed)
        if seed is not None:
            start, nature_seed = np.random.SeedSequence(seed).spawn(2)
            self.engine.reset(start, row=self.start_row)
            self.nature.reset(nature_seed)
        else:
            self.engine.reset(row=self.start_row)
        self._last_step = None
        info = {"row": int(self.engine.row[0]), "lane": int(self.engine.lane[0])}
        if self.render_mode == "human":
            self.render()
        return self.engine.driver_observation()[0], info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Nature acts, then the driver's ``action``; one step of the game."""
        nature_action = self.nature.act_batch(self.engine.nature_view(), {})
        step = self.engine.step(nature_action, np.asarray(action).reshape(1))
        self._last_step = step
        if self.render_mode == "human":
            self.render()
        return (
            self.engine.driver_observation()[0],
            float(step.reward[0]),
            False,
            bool(step.truncated),
            step.driver_info(),
        )

    def render(self) -> str | np.ndarray | None:
        """Draw the road ahead: text (``ansi``, printed for ``human``) or an image."""
        return render.show(self.engine, self.render_mode, self._last_step)
