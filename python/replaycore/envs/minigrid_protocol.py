"""The MiniGrid protocol of the TER code (see DESIGN.md), as gymnasium wrappers.

* observation ``"image"``: the fully observed RGB grid (tiles of 8 pixels, no view-cone
  highlight) resized to 40x40x3 uint8 by nearest neighbour; ``"symbolic"``: minigrid's fully
  observed (width, height, 3) uint8 grid of (object, colour, state) codes, where the agent's
  cell carries its direction. Both are functions of the true state (layout, position,
  direction), so equal states give equal observations.
* actions cut to {0: left, 1: right, 2: forward}.
* rewards: ``+max_steps`` on reaching the goal, ``-max_steps`` on dying in lava (any other
  termination), ``-1`` on every other step. The time limit (``4 * size**2``, 324 for S9) is
  minigrid's own and arrives as ``truncated``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

IMAGE_SIZE = 40
TILE_SIZE = 8
NUM_ACTIONS = 3  # left, right, forward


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
        base = env.unwrapped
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
        from minigrid.wrappers import FullyObsWrapper

        self._full = FullyObsWrapper(env)
        super().__init__(env)
        self.observation_space = self._full.observation_space["image"]

    def observation(self, observation):
        return np.asarray(self._full.observation(observation)["image"], dtype=np.uint8)


def make_minigrid(env_id: str, *, observation: str, fixed_layout: bool, seed: int | None) -> gym.Env:
    """Builds a MiniGrid env with the TER protocol; see the module docstring."""
    import minigrid  # noqa: F401  (registers the MiniGrid-* ids)
    from minigrid.wrappers import ReseedWrapper

    env = gym.make(env_id)
    if fixed_layout:
        # One layout for every episode: reset always reseeds with the same seed.
        env = ReseedWrapper(env, seeds=(0 if seed is None else int(seed),))
    if observation == "image":
        env = ResizedFullRGB(env)
    elif observation == "symbolic":
        env = FullSymbolic(env)
    else:
        raise ValueError(f"observation: expected 'image' or 'symbolic', got {observation!r}")
    env = ThreeActions(env)
    return TERReward(env)
