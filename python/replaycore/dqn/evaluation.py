"""Evaluation: M episodes at a small epsilon, reproducible from (seed, evaluation number)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from replaycore.dqn.agent import DQNAgent


class EvalResult(NamedTuple):
    returns: np.ndarray  # float64 (episodes,)
    lengths: np.ndarray  # int64 (episodes,)


def evaluate(agent: DQNAgent, env: Any, *, episodes: int, epsilon: float, seed: int, obs_dtype: np.dtype) -> EvalResult:
    """Runs ``episodes`` episodes on ``env``. The first reset uses ``seed`` and the exploration
    RNG is seeded with it too, so an evaluation depends only on the network and ``seed``
    (never on earlier evaluations); later episodes continue the env's own RNG."""
    rng = np.random.default_rng(seed)
    returns = np.zeros(episodes, dtype=np.float64)
    lengths = np.zeros(episodes, dtype=np.int64)
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        done = False
        while not done:
            action = agent.act(np.asarray(obs, dtype=obs_dtype), epsilon, rng)
            obs, reward, terminated, truncated, _ = env.step(action)
            returns[episode] += float(reward)
            lengths[episode] += 1
            done = bool(terminated or truncated)
    return EvalResult(returns, lengths)
