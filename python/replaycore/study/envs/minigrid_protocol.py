"""The MiniGrid protocol of the TER code (Hong et al. 2021, its public ``minigrid`` DQN scripts),
as gymnasium wrappers.

* observation ``"image"``: the fully observed RGB grid (tiles of 8 pixels, no view-cone
  highlight) resized to 40x40x3 uint8 by nearest neighbour; ``"symbolic"``: minigrid's fully
  observed (width, height, 3) uint8 grid of (object, colour, state) codes, where the agent's
  cell carries its direction; ``"planes"``: one-hot uint8 planes (:class:`ObjectPlanes`). These
  three are functions of the true state (layout, position, direction), so equal states give
  equal observations. ``"partial"``: the agent's own egocentric 7x7 view (:class:`PartialView`),
  shared by many states: the one partially observed mode, for recurrent agents.
* actions cut to {0: left, 1: right, 2: forward}.
* rewards: ``+max_steps`` on reaching the goal, ``-max_steps`` on dying in lava (any other
  termination), ``-1`` on every other step. The time limit (``4 * size**2``, 324 for S9) is
  minigrid's own and arrives as ``truncated``. ``make_minigrid(..., reward="native")`` keeps
  minigrid's own rewards instead (1 - 0.9 * steps / max_steps at the goal, 0 otherwise).
"""

from __future__ import annotations

import functools
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from replaycore._extras import require
from replaycore.study.observation_modes import check_observation

IMAGE_SIZE = 40
TILE_SIZE = 8
NUM_ACTIONS = 3  # left, right, forward


def reached_goal(episode_return: float) -> bool:
    """Whether an episode ended at the goal, read from its return alone (``episodes.csv``): under
    either reward, exactly the episodes that reach the goal have a positive return. The TER
    reward's goal pays ``max_steps``, more than the at most ``max_steps - 1`` steps before it
    cost; lava and the time limit leave the return below 0. minigrid's own reward is positive
    only at the goal."""
    return episode_return > 0


class ThreeActions(gym.ActionWrapper):
    """Keeps minigrid's first three actions: turn left, turn right, move forward."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.action_space = spaces.Discrete(NUM_ACTIONS)

    def action(self, action):
        action = int(action)
        if not 0 <= action < NUM_ACTIONS:
            raise ValueError(f"action: expected 0 (left), 1 (right) or 2 (forward), got {action}")
        return action


class TERReward(gym.Wrapper):
    """Rewards of the TER code: +max_steps at the goal, -max_steps in lava, -1 otherwise.

    minigrid gives a positive reward only at the goal and 0 on every other step, including a
    step into lava (which terminates); so a terminating step with reward 0 is a death.
    """

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        max_steps = float(self.env.unwrapped.max_steps)
        if terminated:
            reward = max_steps if reward > 0 else -max_steps
        else:
            reward = -1.0
        return obs, reward, terminated, truncated, info


class ResizedFullRGB(gym.ObservationWrapper):
    """The fully observed RGB grid resized to ``size x size x 3`` uint8 by nearest neighbour."""

    def __init__(self, env: gym.Env, size: int = IMAGE_SIZE, tile_size: int = TILE_SIZE) -> None:
        super().__init__(env)
        self.tile_size = tile_size
        base: Any = env.unwrapped  # a MiniGridEnv (width, height)
        height, width = base.height * tile_size, base.width * tile_size
        # Nearest neighbour by pixel centres: output pixel i reads input pixel floor((i + .5) * in / out).
        self._rows = ((np.arange(size) + 0.5) * height / size).astype(np.int64)
        self._cols = ((np.arange(size) + 0.5) * width / size).astype(np.int64)
        self.observation_space = spaces.Box(0, 255, (size, size, 3), np.uint8)

    def observation(self, observation):
        full = self.env.unwrapped.get_frame(highlight=False, tile_size=self.tile_size)
        return np.ascontiguousarray(full[np.ix_(self._rows, self._cols)], dtype=np.uint8)


class FullSymbolic(gym.ObservationWrapper):
    """minigrid's fully observed grid encoding, (width, height, 3) uint8."""

    def __init__(self, env: gym.Env) -> None:
        FullyObsWrapper = require("minigrid.wrappers", "replaycore.study.envs.minigrid_protocol").FullyObsWrapper

        self._full = FullyObsWrapper(env)
        super().__init__(env)
        self.observation_space = cast(spaces.Dict, self._full.observation_space)["image"]

    def observation(self, observation):
        return np.asarray(self._full.observation(observation)["image"], dtype=np.uint8)


# Channels of the "planes" observation: one per object type, then the agent's cell once per
# direction (minigrid's agent_dir: 0 right, 1 down, 2 left, 3 up).
PLANE_OBJECTS = ("wall", "lava", "goal")
AGENT_DIRECTIONS = ("right", "down", "left", "up")
PLANE_CHANNELS = PLANE_OBJECTS + tuple(f"agent_{d}" for d in AGENT_DIRECTIONS)


class ObjectPlanes(gym.ObservationWrapper):
    """The fully observed grid as (width, height, 7) uint8 one-hot planes, ``PLANE_CHANNELS``.

    Why planes: in the symbolic codes the agent's direction is one small integer in one channel
    of one cell, and every cell is non-zero, so two states differ by a tiny fraction of the
    input norm and a Q-network cannot tell them apart. Here an empty floor cell is all zeros,
    and each (position, direction) of the agent lights exactly one entry of its own channel.
    Cost: one pass over the grid's cells per step (81 for S9). Environments holding other
    objects (doors, keys, ...) are refused with a ValueError naming the object.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        base: Any = env.unwrapped  # a MiniGridEnv (width, height)
        self._channel = {name: i for i, name in enumerate(PLANE_OBJECTS)}
        self.observation_space = spaces.Box(0, 1, (base.width, base.height, len(PLANE_CHANNELS)), np.uint8)

    def observation(self, observation):
        base = self.env.unwrapped
        width, height = base.width, base.height
        planes = np.zeros((width, height, len(PLANE_CHANNELS)), dtype=np.uint8)
        for index, cell in enumerate(base.grid.grid):  # row-major: index = y * width + x
            if cell is None:
                continue
            channel = self._channel.get(cell.type)
            if channel is None:
                raise ValueError(f"observation 'planes': supports objects {PLANE_OBJECTS}, found a {cell.type!r}")
            planes[index % width, index // width, channel] = 1
        x, y = base.agent_pos
        planes[x, y, len(PLANE_OBJECTS) + int(base.agent_dir)] = 1
        return planes


class PartialView(gym.ObservationWrapper):
    """minigrid's egocentric partial view, (7, 7, 3) uint8 (object, colour, state) codes of the
    cells in front of and beside the agent, walls occluding what lies behind them. The space's
    bound is the largest code (10, the agent's object code), so the network's input scale
    1 / high maps the codes into [0, 1]."""

    def __init__(self, env: gym.Env) -> None:
        constants = require("minigrid.core.constants", "replaycore.study.envs.minigrid_protocol")
        super().__init__(env)
        view = cast(spaces.Dict, env.observation_space)["image"]
        high = max(len(constants.OBJECT_TO_IDX), len(constants.COLOR_TO_IDX), len(constants.STATE_TO_IDX)) - 1
        self.observation_space = spaces.Box(0, high, view.shape, np.uint8)

    def observation(self, observation):
        return np.asarray(observation["image"], dtype=np.uint8)


def _placeholder_view(base) -> dict:
    """minigrid's observation dict with an all-zero partial view in place of the real one (a new
    array each call: gymnasium warns when two observations share one)."""
    return {
        "image": np.zeros(base._placeholder_shape, dtype=np.uint8),
        "direction": base.agent_dir,
        "mission": base.mission,
    }


def skip_partial_view(base) -> None:
    """Makes minigrid's ``gen_obs`` (the agent's 7x7 partial view, computed on every step and
    reset) return an all-zero placeholder of the same shape and dtype. All three observations
    here are computed from the full state, so the partial view is never read, and computing it
    is about half the cost of an env step. The placeholder keeps the space checks passing."""
    base._placeholder_shape = base.observation_space["image"].shape
    base.gen_obs = functools.partial(_placeholder_view, base)  # a partial of a module function pickles


OBSERVATION_WRAPPERS = {
    "image": ResizedFullRGB,
    "symbolic": FullSymbolic,
    "planes": ObjectPlanes,
    "partial": PartialView,
}


def make_minigrid(
    env_id: str, *, observation: str, fixed_layout: bool, seed: int | None, reward: str = "ter"
) -> gym.Env:
    """Builds a MiniGrid env with the TER protocol; see the module docstring. ``reward="native"``
    keeps minigrid's own rewards (1 - 0.9 * steps / max_steps at the goal, 0 otherwise) in place
    of the TER code's."""
    if reward not in ("ter", "native"):
        raise ValueError(f"reward: expected 'ter' or 'native', got {reward!r}")
    ReseedWrapper = require("minigrid.wrappers", f"the environment {env_id!r}").ReseedWrapper  # registers MiniGrid-*

    env = gym.make(env_id)
    if observation != "partial":  # only the partial mode reads minigrid's own view
        skip_partial_view(env.unwrapped)
    if fixed_layout:
        # One layout for every episode: reset always reseeds with the same seed.
        env = ReseedWrapper(env, seeds=(0 if seed is None else int(seed),))
    env = OBSERVATION_WRAPPERS[check_observation(observation)](env)
    env = ThreeActions(env)
    return TERReward(env) if reward == "ter" else env
