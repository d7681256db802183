"""The seeding wrapper every environment of the study is built with."""

from __future__ import annotations

import gymnasium as gym


class SeedFirstReset(gym.Wrapper):
    """Seeds the first ``reset()`` (and the action space) when it is called without a seed.

    Later resets continue the same RNG stream, so a seeded env gives a reproducible
    sequence of episodes (MiniGrid: a reproducible sequence of random layouts).
    """

    def __init__(self, env: gym.Env, seed: int | None, *, seed_reset: bool = True) -> None:
        super().__init__(env)
        self._pending_seed = seed if seed_reset else None
        if seed is not None:
            self.action_space.seed(seed)

    def reset(self, *, seed=None, options=None):
        if seed is None and self._pending_seed is not None:
            seed = self._pending_seed
        self._pending_seed = None
        return self.env.reset(seed=seed, options=options)
