"""# Multi-lane driving against nature

| | |
|---|---|
| Import | `import nature_game; nature_game.env(road="fig4")`, or `from nature_game import multilane_v0` |
| Registry | `pettingzoo.make("aec", "nature_game/multilane-v0")` (and `"parallel"`), after `import nature_game` |
| Actions | Discrete (nature: MultiDiscrete with terrain control) |
| Parallel API | Yes |
| Manual control | No |
| Agents | `agents = ['nature_0', 'driver_0']` |
| Number of agents | 2 |
| Action shape | nature: `(1,)`, or `(2,)` with terrain control; driver: `(1,)` |
| Action values | nature: `[0, n_lane_sets)` (and `[0, n_terrain)`); driver: `[0, 3)` |
| Observation shape | nature: `{"observation": (2 + W,), "action_mask": (n_lane_sets,)}`; driver: `(2 + W,)` |
| Observation values | nature: `[0, L)`, `[0, W)`, then `[1, H + 1]` per lane; driver: `[0, W)`, `[0, region_length)`, then `[1, H + 1]` per lane |

The driving task of Rosman & Ramamoorthy, "A Game-Theoretic Procedure for
Learning Hierarchically Structured Strategies" (ICRA 2010, section III.A),
after Abbeel & Ng's driving domain, as a two-player game in which **nature is
an explicit agent**. A driver drives a multi-lane road, a grid of `W` lanes by
`L` rows with a paved or unpaved surface per cell, lap after lap (the road
repeats). It wants to stay on the paved cells and avoid the cars. Nature
generates the cars and, when terrain control is on, changes the terrain of
each region the driver is about to enter. The rules are those of
`nature_game/game/engine.py` (docs/game.md, "One time step"); this environment is that engine with
one game.

Each cycle, **nature acts first, then the driver**, then the world advances:
the driver moves one lane (or stays) and one row; every car comes one row
closer, and one that reaches the driver's lane is a collision; nature's new
cars appear `H` rows ahead. The game is zero-sum: nature's reward is minus
the driver's.

### Arguments

``` python
nature_game.env(
    road="R1", horizon=5, max_spawn=None, paved_reward=0.0, unpaved_reward=-1.0,
    collision_reward=-1.0, terrain_control=False, start_row=0, max_steps=500,
    render_mode=None,
)
```

`road`: a `nature_game.Road`, the name of a built-in road (`scenarios.names()`:
`R1` .. `R8`, the region templates, `fig4`, `fig5`, `a` .. `k`) or the path of
a road file.

`horizon`: `H`, how many rows ahead the cars are seen and spawned.

`max_spawn`: the most cars nature may spawn in one step (default: 2, or 1 on a road
of one lane).

`paved_reward`, `unpaved_reward`: the driver's reward for moving into a paved
or an unpaved cell.

`collision_reward`: added to the driver's reward on a collision.

`terrain_control`: whether nature also picks the terrain of each region as the
driver enters it (see the catalogue below).

`start_row`: the row where every episode starts (the start lane is drawn
uniformly at `reset(seed=...)`).

`max_steps`: truncate the episode after this many cycles.

`render_mode`: `"ansi"` (a string drawing of the road ahead), `"rgb_array"`
(an image of it), `"human"` (prints the string) or `None`.

### Observation space

The driver sees an int64 array of `2 + W` numbers:

| index | meaning | values |
|---|---|---|
| 0 | the driver's lane | `0 .. W-1` |
| 1 | its row within the current region, `row mod region_length` | `0 .. region_length-1` |
| 2 + l | distance to the car in lane `l` | `1 .. H`, or `H + 1` for no car |

Nature sees the whole state, `{"observation", "action_mask"}`. Its
`"observation"` is an int64 array of `2 + W` numbers:

| index | meaning | values |
|---|---|---|
| 0 | the driver's row | `0 .. L-1` |
| 1 | the driver's lane | `0 .. W-1` |
| 2 + l | distance to the car in lane `l` | `1 .. H`, or `H + 1` for no car |

Its `"action_mask"` is an int8 array with a 1 for every spawn action that only
uses lanes holding no car. With terrain control it is the pair
`(spawn mask, terrain mask)`; the terrain mask allows every catalogue entry
when the driver is about to enter a new region and only `0` (`as_given`)
otherwise.

### Action space

The driver: `0` move left, `1` stay, `2` move right (moving past the edge
leaves the lane unchanged).

Nature: an index into the lane sets of size `0 .. max_spawn`, by size and
then in lexicographic order. For 5 lanes and `max_spawn=2`:

| action | lanes that receive a car |
|---|---|
| 0 | none |
| 1 .. 5 | lane 0 .. 4 |
| 6, 7, 8, 9 | (0, 1), (0, 2), (0, 3), (0, 4) |
| 10, 11, 12 | (1, 2), (1, 3), (1, 4) |
| 13, 14 | (2, 3), (2, 4) |
| 15 | (3, 4) |

`env.unwrapped.rules.lanes_of(action)` decodes any action and
`rules.action_of(lanes)` encodes one. With terrain control, nature's action
is `[spawn, terrain]`, and `terrain` indexes this catalogue (for regions of 5
rows by 5 lanes):

| terrain | change to the region the driver enters |
|---|---|
| 0 | `as_given`: the region as the road draws it |
| 1 + 5 r + l | `pothole(r, l)`: cell (row `r` of the region, lane `l`) becomes unpaved |
| 26 | `narrowing`: the outermost paved cell of each row becomes unpaved (the one farthest from the centre lane; the left one on a tie) |

An action that the mask rules out raises `nature_game.IllegalActionError`; it
is never dropped or changed.

### Rewards

For the cell the driver moved into: `paved_reward` (0) if it is paved,
`unpaved_reward` (-1) if not, plus `collision_reward` (-1) on a collision.
Nature receives minus the driver's reward. Rewards are given at the end of
each cycle, so nature sees the cycle's reward at its next turn.

`infos["driver_0"]` holds `row` and `lane` (where the driver now is),
`deviation` and `collision` (0 or 1 for this step); `infos["nature_0"]` holds
`spawned`, the tuple of lanes that received a car. After `reset`,
`infos["driver_0"]` holds the start `row` and `lane`.

### Version History

* v0: Initial version (nature-game 0.1.0).
"""

from __future__ import annotations

from os import PathLike
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv
from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_wrapper_fn

import scenarios
from nature_game.base import checks
from nature_game.base.errors import IllegalActionError
from nature_game.envs import render
from nature_game.envs.spaces import FastDiscrete
from nature_game.game.engine import Engine, Step
from nature_game.game.road import Road
from nature_game.game.rules import Rules
from nature_game.policies.policy import DRIVER, NATURE

__all__ = ["env", "parallel_env", "raw_env"]


class raw_env(AECEnv[str, Any, Any]):
    """The multi-lane driving game as a PettingZoo AEC environment (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "multilane_v0",
        "render_modes": list(render.RENDER_MODES),
        "is_parallelizable": True,
        "render_fps": 4,
    }

    def __init__(
        self,
        road: Road | str | PathLike[str] = "R1",
        *,
        horizon: int = 5,
        max_spawn: int | None = None,
        paved_reward: float = 0.0,
        unpaved_reward: float = -1.0,
        collision_reward: float = -1.0,
        terrain_control: bool = False,
        start_row: int = 0,
        max_steps: int = 500,
        render_mode: str | None = None,
    ) -> None:
        super().__init__()
        self.rules = Rules(
            scenarios.resolve(road),
            horizon=horizon,
            max_spawn=max_spawn,
            paved_reward=paved_reward,
            unpaved_reward=unpaved_reward,
            collision_reward=collision_reward,
            terrain_control=terrain_control,
        )
        self.engine = Engine(self.rules, batch_size=1, max_steps=max_steps)
        last = self.rules.road.length - 1
        self.start_row = checks.integer(
            "start_row", start_row, low=0, high=last, what=f"a row of the road, 0..{last}"
        )
        self.render_mode = render.check_mode(render_mode)
        self.possible_agents = [NATURE, DRIVER]
        self._build_spaces()
        self._pending: tuple[np.ndarray, np.ndarray | None] | None = None
        self._last_step: Step | None = None

    def _build_spaces(self) -> None:
        rules = self.rules
        lanes, horizon = rules.lanes, rules.horizon
        distance_low = [1] * lanes
        distance_high = [horizon + 1] * lanes
        mask = spaces.Box(0, 1, shape=(rules.n_lane_sets,), dtype=np.int8)
        if rules.terrain_control:
            mask = spaces.Tuple((mask, spaces.Box(0, 1, shape=(rules.n_terrain,), dtype=np.int8)))
            nature_action = spaces.MultiDiscrete([rules.n_lane_sets, rules.n_terrain])
        else:
            nature_action = FastDiscrete(rules.n_lane_sets)
        nature_state = spaces.Box(
            low=np.array([0, 0, *distance_low]),
            high=np.array([rules.road.length - 1, lanes - 1, *distance_high]),
            dtype=np.int64,
        )
        self.observation_spaces = {
            NATURE: spaces.Dict({"observation": nature_state, "action_mask": mask}),
            DRIVER: spaces.Box(
                low=np.array([0, 0, *distance_low]),
                high=np.array([lanes - 1, rules.road.region_length - 1, *distance_high]),
                dtype=np.int64,
            ),
        }
        self.action_spaces = {NATURE: nature_action, DRIVER: FastDiscrete(3)}
        self.state_space = nature_state

    def observation_space(self, agent: str) -> gymnasium.Space:
        """The agent's observation space (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.Space:
        """The agent's action space (the same object on every call)."""
        return self.action_spaces[agent]

    # -- episode ---------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        """Start an episode at ``start_row`` in a uniformly drawn lane, with no cars.

        ``seed`` re-seeds the start-lane draw; ``options`` is accepted for the
        API and not used.
        """
        self.engine.reset(seed, row=self.start_row)
        self.agents = self.possible_agents[:]
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos = {
            NATURE: {"spawned": ()},
            DRIVER: {"row": int(self.engine.row[0]), "lane": int(self.engine.lane[0])},
        }
        self.agent_selection = NATURE
        self._pending = None
        self._last_step = None
        if self.render_mode == "human":
            self.render()

    def observe(self, agent: str) -> Any:
        """The agent's observation of the current state."""
        if agent == NATURE:
            return self.engine.nature_view(0)
        return self.engine.driver_observation()[0]

    def state(self) -> np.ndarray:
        """The whole state: the driver's row and lane, then the car distance per lane."""
        return self.engine.nature_observation()[0]

    def step(self, action: Any) -> None:
        """Take the action of ``agent_selection``; the world advances after the driver's.

        The bookkeeping is PettingZoo's (``_cumulative_rewards`` of the agent
        that acts restart from 0, then every agent's ``rewards`` are added),
        written out for the two agents, since this runs at every turn.
        """
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        if action is None:
            raise IllegalActionError(f"{agent} must act (None is only for agents that are done)")
        if agent == NATURE:
            self._pending = self.engine.check_nature_action(action)
            self.rewards[NATURE] = self.rewards[DRIVER] = 0.0
            self._cumulative_rewards[NATURE] = 0.0
            self.agent_selection = DRIVER
            return
        spawn, terrain = self._pending
        step = self.engine.step_unchecked(
            spawn, self.engine.check_driver_action(action), terrain=terrain
        )
        reward = step.reward.item(0)
        self.rewards[DRIVER] = reward
        self.rewards[NATURE] = -reward
        self._cumulative_rewards[DRIVER] = reward
        self._cumulative_rewards[NATURE] -= reward
        self.infos[DRIVER] = step.driver_info()
        self.infos[NATURE] = {"spawned": self.rules.lane_sets[self._pending[0].item(0)]}
        if step.truncated:
            self.truncations = dict.fromkeys(self.agents, True)
        self._last_step = step
        self.agent_selection = NATURE
        if self.render_mode == "human":
            self.render()

    # -- rendering -------------------------------------------------------------

    def render(self) -> str | np.ndarray | None:
        """Draw the road ahead: text (``ansi``, printed for ``human``) or an image (``rgb_array``)."""
        return render.show(self.engine, self.render_mode, self._last_step)

    def close(self) -> None:
        """Nothing to release: rendering opens no window."""


def env(**kwargs: Any) -> AECEnv:
    """The AEC environment with PettingZoo's usual wrappers (arguments as for ``raw_env``)."""
    environment = raw_env(**kwargs)
    environment = wrappers.AssertOutOfBoundsWrapper(environment)
    return wrappers.OrderEnforcingWrapper(environment)


#: The parallel version: both agents act at once, nature's action applied first.
parallel_env = parallel_wrapper_fn(env)
