"""Train stable-baselines3's DQN on a MinAtar game with a replaycore replay buffer.

    python examples/sb3_dqn.py --game breakout --buffer usr --steps 200000

The swap from stock SB3 is one import and two keyword arguments:

    from replaycore.sb3 import DQN, UniformStateReplayBuffer
    model = DQN(..., replay_buffer_class=UniformStateReplayBuffer,
                replay_buffer_kwargs=dict(encoder=replaycore.ExactHash()))

``replaycore.sb3.DQN`` is SB3's DQN; with a prioritized buffer (``per``, ``ter``) it also weights
the loss by the importance-sampling weights and updates the priorities. Needs the sb3 and envs
extras (on a machine with no GPU, the CPU build of torch first):

    pip install torch --index-url https://download.pytorch.org/whl/cpu   # optional, first: CPU-only torch
    pip install 'replaycore[sb3,envs]'

A correct run: the default (MinAtar Breakout, ``usr``, 100,000 steps; about 13 minutes on one
core of a heavily loaded 2-core machine) logs SB3's progress tables, whose ``ep_rew_mean``
rises from about 0.4 (a near-random policy, while epsilon falls over the first 10,000 steps)
to about 4, and ends with ``breakout / usr: evaluation return ...``: 3.40 +- 2.24 over 5
episodes in one run of seed 0.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

import replaycore as rc
from replaycore.study.envs import make_env
from replaycore.sb3 import DQN, SB3_BUFFERS


class MinAtarCNN(BaseFeaturesExtractor):
    """MinAtar's network body (Young & Tian 2019): one 3x3 convolution with 16 channels, then a
    dense layer. Observations arrive as (batch, 10, 10, channels) 0/1 grids."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 128) -> None:
        super().__init__(observation_space, features_dim)
        height, width, channels = observation_space.shape
        self.body = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=3, stride=1),
            nn.ReLU(),
            nn.Flatten(),
            nn.Linear(16 * (height - 2) * (width - 2), features_dim),
            nn.ReLU(),
        )

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.body(observations.permute(0, 3, 1, 2))  # channels first for Conv2d


class AnnealBeta(BaseCallback):
    """Anneals PER's importance-sampling exponent linearly to 1 over training (Schaul et al., 2016)."""

    def __init__(self, total_steps: int) -> None:
        super().__init__()
        self.total_steps = total_steps
        self.start_beta: float | None = None

    def _on_step(self) -> bool:
        buffer = self.model.replay_buffer
        if self.start_beta is None:
            self.start_beta = buffer.beta
        progress = min(self.num_timesteps / self.total_steps, 1.0)
        buffer.beta = self.start_beta + progress * (1.0 - self.start_beta)
        return True


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument("--game", default="breakout", help="freeway, breakout, asterix, space-invaders or seaquest")
    parser.add_argument("--buffer", default="usr", choices=sorted(SB3_BUFFERS), help="replaycore sampler")
    parser.add_argument("--steps", type=int, default=100_000, help="environment steps to train for")
    parser.add_argument("--buffer-size", type=int, default=100_000, help="replay buffer capacity")
    parser.add_argument("--learning-starts", type=int, default=5_000, help="steps before the first gradient step")
    parser.add_argument("--seed", type=int, default=0, help="seed of SB3, the env and the buffer")
    parser.add_argument("--device", default="auto", help="auto, cpu or cuda")
    parser.add_argument("--eval-episodes", type=int, default=5, help="episodes of the final evaluation")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    buffer_class = SB3_BUFFERS[args.buffer]
    # MinAtar observations are discrete, so exact state keys.
    buffer_kwargs = {"encoder": rc.ExactHash()} if rc.BUFFERS[args.buffer].draws_by_state() else {}
    model = DQN(
        "CnnPolicy",  # with MinAtar's small network: SB3's default NatureCNN needs images of 36x36 or more
        make_env(args.game, seed=args.seed),
        learning_rate=1e-4,
        buffer_size=args.buffer_size,
        learning_starts=args.learning_starts,
        batch_size=32,
        train_freq=4,
        target_update_interval=1_000,
        exploration_fraction=0.1,
        exploration_final_eps=0.01,
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=buffer_kwargs,
        policy_kwargs=dict(features_extractor_class=MinAtarCNN, net_arch=[]),
        seed=args.seed,
        device=args.device,
        verbose=1,
    )
    callback = AnnealBeta(args.steps) if model.replay_buffer.prioritized else None
    model.learn(args.steps, callback=callback, log_interval=20)

    eval_env = Monitor(make_env(args.game, seed=args.seed + 1))
    mean, std = evaluate_policy(model, eval_env, n_eval_episodes=args.eval_episodes)
    core = model.replay_buffer.replaycore_buffer
    print(f"{args.game} / {args.buffer}: evaluation return {mean:.2f} +- {std:.2f} over {args.eval_episodes} episodes")
    print(f"buffer: {len(core)} transitions, {core.num_states} distinct states, {core.num_state_actions} state-actions")


if __name__ == "__main__":
    main()
