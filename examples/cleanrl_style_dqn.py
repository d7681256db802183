"""A single-file, CleanRL-style DQN on a MinAtar or Atari game with a replaycore replay buffer.

    python examples/cleanrl_style_dqn.py --game breakout --buffer per --total-timesteps 200000
    python examples/cleanrl_style_dqn.py --game ALE/Breakout-v5 --buffer uer --total-timesteps 10000000

MinAtar games get MinAtar's small network; Atari games (``ALE/...``, needs the ``atari``
extra) the DQN preprocessing of ``replaycore.study.envs.make_env`` and the Nature CNN, and the buffer
recognises the (4, 84, 84) frame stacks and stores each 84x84 frame once instead of eight
times (``frame_stack="auto"``; the Atari run is for a GPU: 10M steps, as CleanRL's
``dqn_atari.py``).

CleanRL's scripts build ``stable_baselines3.common.buffers.ReplayBuffer(buffer_size,
obs_space, action_space, device, handle_timeout_termination=False)`` and call
``rb.add(obs, real_next_obs, actions, rewards, terminations, infos)`` and ``rb.sample(batch_size)``.
Swapping in replaycore is the buffer class; those calls stay. Two optional additions use
what replaycore's samples carry: ``data.weights`` (importance-sampling weights, all 1 without
priorities) and ``rb.update_priorities(data.indices, td_errors)`` (a no-op without priorities).

A correct run: the default (MinAtar Breakout, ``usr``, 100,000 steps; about 22 minutes on one
core of a heavily loaded 2-core machine) prints a ``global_step=..., episodic_return=...``
line per episode, whose returns rise from about 0.4 over the first 10,000 steps (a near-random
policy) to about 6 over the last 10,000 (5.8 in one run of seed 1), then the buffer's size.
"""

from __future__ import annotations

import argparse
import random
import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

import replaycore as rc
from replaycore.study.envs import make_env
from replaycore.sb3 import SB3_BUFFERS


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--game",
        default="breakout",
        help="MinAtar: freeway, breakout, asterix, space-invaders, seaquest; or ALE/<Game>-v5",
    )
    parser.add_argument("--buffer", default="usr", choices=sorted(SB3_BUFFERS), help="replaycore sampler")
    parser.add_argument("--seed", type=int, default=1, help="seed of the envs, torch and the buffer")
    parser.add_argument("--total-timesteps", type=int, default=100_000, help="environment steps, over all envs")
    parser.add_argument("--num-envs", type=int, default=1, help="parallel envs (a gymnasium SyncVectorEnv)")
    parser.add_argument("--learning-rate", type=float, default=2.5e-4, help="Adam step size")
    parser.add_argument("--buffer-size", type=int, default=100_000, help="replay buffer capacity")
    parser.add_argument("--gamma", type=float, default=0.99, help="discount")
    parser.add_argument("--n-step", type=int, default=1, help="steps of the sampled returns (the buffer's n_step)")
    parser.add_argument("--target-network-frequency", type=int, default=1_000, help="steps between target copies")
    parser.add_argument("--batch-size", type=int, default=32, help="transitions per gradient step")
    parser.add_argument("--start-e", type=float, default=1.0, help="initial exploration epsilon")
    parser.add_argument("--end-e", type=float, default=0.01, help="final exploration epsilon")
    parser.add_argument(
        "--exploration-fraction",
        type=float,
        default=0.1,
        help="fraction of --total-timesteps over which epsilon decays",
    )
    parser.add_argument("--learning-starts", type=int, default=5_000, help="steps before the first gradient step")
    parser.add_argument("--train-frequency", type=int, default=4, help="steps between gradient steps")
    parser.add_argument("--cuda", action=argparse.BooleanOptionalAction, default=True, help="use CUDA if available")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    return parser.parse_args()


class QNetwork(nn.Module):
    """MinAtar's network (Young & Tian 2019) on (batch, 10, 10, channels) 0/1 grids."""

    def __init__(self, envs: gym.vector.VectorEnv) -> None:
        super().__init__()
        height, width, channels = envs.single_observation_space.shape
        self.network = nn.Sequential(
            nn.Conv2d(channels, 16, kernel_size=3, stride=1),
            nn.ReLU(),
            nn.Flatten(),
            nn.Linear(16 * (height - 2) * (width - 2), 128),
            nn.ReLU(),
            nn.Linear(128, envs.single_action_space.n),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x.permute(0, 3, 1, 2).float())


class NatureQNetwork(nn.Module):
    """The Nature DQN network (Mnih et al. 2015) on (batch, 4, 84, 84) uint8 frame stacks."""

    def __init__(self, envs: gym.vector.VectorEnv) -> None:
        super().__init__()
        stack = envs.single_observation_space.shape[0]
        self.network = nn.Sequential(
            nn.Conv2d(stack, 32, kernel_size=8, stride=4),
            nn.ReLU(),
            nn.Conv2d(32, 64, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Conv2d(64, 64, kernel_size=3, stride=1),
            nn.ReLU(),
            nn.Flatten(),
            nn.Linear(64 * 7 * 7, 512),
            nn.ReLU(),
            nn.Linear(512, envs.single_action_space.n),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x.float() / 255.0)


def linear_schedule(start_e: float, end_e: float, duration: float, t: int) -> float:
    slope = (end_e - start_e) / duration
    return max(slope * t + start_e, end_e)


def main() -> None:
    args = parse_args()
    random.seed(args.seed)
    np.random.seed(args.seed)  # also seeds the buffer's sampling RNG (it draws its seed from numpy)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    device = torch.device("cuda" if torch.cuda.is_available() and args.cuda else "cpu")

    # SAME_STEP autoreset: a finished episode's last observation arrives in infos["final_obs"].
    envs = gym.vector.SyncVectorEnv(
        [lambda i=i: make_env(args.game, seed=args.seed + i) for i in range(args.num_envs)],
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    atari = args.game.startswith("ALE/")
    network = NatureQNetwork if atari else QNetwork
    q_network = network(envs).to(device)
    optimizer = torch.optim.Adam(q_network.parameters(), lr=args.learning_rate)
    target_network = network(envs).to(device)
    target_network.load_state_dict(q_network.state_dict())

    # The one changed line: replaycore's class instead of SB3's ReplayBuffer, same arguments.
    rb = SB3_BUFFERS[args.buffer](
        args.buffer_size,
        envs.single_observation_space,
        envs.single_action_space,
        device,
        n_envs=args.num_envs,
        handle_timeout_termination=False,
        n_step=args.n_step,
        gamma=args.gamma,
        **({"encoder": rc.ExactHash()} if rc.BUFFERS[args.buffer].draws_by_state() else {}),
    )

    start_time = time.time()
    episode_return = np.zeros(args.num_envs)
    obs, _ = envs.reset(seed=args.seed)
    for global_step in range(args.total_timesteps // args.num_envs):
        epsilon = linear_schedule(
            args.start_e, args.end_e, args.exploration_fraction * args.total_timesteps, global_step * args.num_envs
        )
        if random.random() < epsilon:
            actions = np.array([envs.single_action_space.sample() for _ in range(envs.num_envs)])
        else:
            with torch.no_grad():
                actions = torch.argmax(q_network(torch.as_tensor(obs, device=device)), dim=1).cpu().numpy()

        next_obs, rewards, terminations, truncations, infos = envs.step(actions)
        episode_return += rewards
        done = terminations | truncations
        for idx in np.flatnonzero(done):
            print(f"global_step={global_step * args.num_envs}, episodic_return={episode_return[idx]:.1f}")
            episode_return[idx] = 0.0

        # CleanRL replaces next_obs of truncated episodes only; replaycore's state-keyed samplers
        # (TER's terminal set, USR/USAR's keys) also want the true last observation of terminated ones.
        real_next_obs = next_obs.copy()
        for idx in np.flatnonzero(done):
            real_next_obs[idx] = infos["final_obs"][idx]
        rb.add(obs, real_next_obs, actions, rewards, terminations, infos)
        obs = next_obs

        step = global_step * args.num_envs
        if step > args.learning_starts:
            if global_step % args.train_frequency == 0:
                data = rb.sample(args.batch_size)
                with torch.no_grad():
                    target_max, _ = target_network(data.next_observations).max(dim=1)
                    # discounts: gamma**m of each n-step row; None with one-step returns.
                    discount = args.gamma if data.discounts is None else data.discounts.flatten()
                    td_target = data.rewards.flatten() + discount * target_max * (1 - data.dones.flatten())
                old_val = q_network(data.observations).gather(1, data.actions).squeeze(1)
                # Importance-weighted squared TD error (the weights are 1 without priorities).
                loss = (data.weights.flatten() * F.mse_loss(td_target, old_val, reduction="none")).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                rb.update_priorities(data.indices, (td_target - old_val).detach())
                if global_step % 1_000 == 0:
                    sps = int(step / (time.time() - start_time))
                    print(f"step={step} loss={loss.item():.4f} q={old_val.mean().item():.3f} SPS={sps}")

            if global_step % args.target_network_frequency == 0:
                target_network.load_state_dict(q_network.state_dict())

    core = rb.replaycore_buffer
    print(f"buffer: {len(core)} transitions, {core.num_states} distinct states, {core.num_state_actions} state-actions")
    print(f"buffer memory: {core.nbytes / 1e6:.1f} MB ({core.stored_frames} distinct frames with frame_stack)")
    envs.close()


if __name__ == "__main__":
    main()
