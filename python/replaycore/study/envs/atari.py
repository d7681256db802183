"""Atari 2600 games through ale-py with the standard DQN preprocessing, built from gymnasium's
own wrappers (needs ``pip install 'replaycore[atari]'``: ale-py, which ships the ROMs, and
opencv for the resize).

``make_atari_env("ALE/Breakout-v5")`` (or ``"breakout"``) gives (4, 84, 84) uint8 observations:

* the ALE's own frame skip off (``frameskip=1``) so that ``AtariPreprocessing`` does it:
  4 frames per step, the maximum of the last two frames, grayscale, 84x84, up to 30 no-ops at
  reset (Mnih et al. 2015);
* ``FrameStackObservation`` of the last 4 preprocessed frames, padded at an episode's start
  with copies of the reset frame (``padding_type="reset"``); stacked on axis 0;
* sticky actions with probability 0.25 (Machado et al. 2018, the default of the ALE's v5 games)
  or 0 for the Nature protocol (``sticky_actions=0.0``);
* a life loss is not terminal (Machado et al. 2018 recommend against it; pass
  ``terminal_on_life_loss=True`` for the Nature protocol);
* episodes end at 108,000 frames (30 minutes of play), as a truncation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from replaycore._extras import require
from replaycore._validation import positive_int
from replaycore.study.envs.seeding import SeedFirstReset

# Machado et al. (2018), "Revisiting the Arcade Learning Environment", and the v5 default.
DEFAULT_STICKY_ACTIONS = 0.25
DEFAULT_FRAME_STACK = 4


def atari_id(name: str) -> str:
    """``"breakout"`` or ``"space-invaders"`` -> ``"ALE/Breakout-v5"``, ``"ALE/SpaceInvaders-v5"``;
    a full ``ALE/...`` id is returned unchanged."""
    if name.startswith("ALE/"):
        return name
    return "ALE/" + "".join(part.capitalize() for part in name.replace("_", "-").split("-")) + "-v5"


def make_atari_env(
    name: str,
    *,
    seed: int | None = None,
    sticky_actions: float = DEFAULT_STICKY_ACTIONS,
    frame_stack: int = DEFAULT_FRAME_STACK,
    terminal_on_life_loss: bool = False,
    noop_max: int = 30,
    **ale_options: Any,
) -> gym.Env:
    """An Atari game with the DQN preprocessing above; ``seed`` seeds the first reset.

    ``ale_options`` go to ``gymnasium.make`` (for example ``full_action_space=True``).
    """
    ale_py = require("ale_py", f"the environment {name!r}")
    if not isinstance(sticky_actions, (int, float)) or not 0.0 <= sticky_actions <= 1.0:
        raise ValueError(f"sticky_actions: expected a probability in [0, 1], got {sticky_actions!r}")
    frame_stack = positive_int("frame_stack", frame_stack)
    gym.register_envs(ale_py)
    env_id = atari_id(name)
    env = gym.make(env_id, frameskip=1, repeat_action_probability=float(sticky_actions), **ale_options)
    env = gym.wrappers.AtariPreprocessing(
        env, noop_max=noop_max, frame_skip=4, screen_size=84, terminal_on_life_loss=terminal_on_life_loss
    )
    if frame_stack > 1:
        env = gym.wrappers.FrameStackObservation(env, frame_stack, padding_type="reset")
    return SeedFirstReset(env, seed)
