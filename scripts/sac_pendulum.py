"""SAC on Pendulum-v1 with replaycore's buffers against SB3's own: does continuous-action
storage learn as SB3's buffer does?

    python scripts/sac_pendulum.py [--steps 8000] [--seeds 0 1] [--out bench/results/sac_pendulum.json]

Each run trains SB3's SAC (learning rate 1e-3, as RL Zoo's Pendulum setting; networks 64x64,
batch 256, updates from step 1,000) with one buffer, then evaluates the deterministic policy
over 10 episodes. Prints a markdown table of the mean evaluation return per buffer and seed.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.evaluation import evaluate_policy

from replaycore.sb3 import SB3_BUFFERS

# The study's chosen grid, not every sampler: SB3's own buffer against UER, PER and USR (USAR
# keys actions, which are continuous here; TER and PSR add nothing to this question).
BUFFERS = {"sb3": ReplayBuffer, **{name: SB3_BUFFERS[name] for name in ("uer", "per", "usr")}}


def run(name: str, seed: int, steps: int) -> dict:
    torch.set_num_threads(1)
    model = SAC(
        "MlpPolicy",
        gym.make("Pendulum-v1"),
        learning_rate=1e-3,
        buffer_size=steps,
        learning_starts=1_000,
        batch_size=256,
        policy_kwargs={"net_arch": [64, 64]},
        replay_buffer_class=BUFFERS[name],
        seed=seed,
        device="cpu",
    )
    start = time.process_time()
    model.learn(steps)
    cpu = time.process_time() - start
    mean, std = evaluate_policy(model, gym.make("Pendulum-v1"), n_eval_episodes=10, deterministic=True)
    return {
        "buffer": name,
        "seed": seed,
        "steps": steps,
        "eval_mean": float(mean),
        "eval_std": float(std),
        "cpu_s": cpu,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--out", default="sac_pendulum.json")
    args = parser.parse_args()
    results = []
    for seed in args.seeds:
        for name in BUFFERS:
            results.append(run(name, seed, args.steps))
            r = results[-1]
            print(
                f"{name} seed {seed}: {r['eval_mean']:.1f} +- {r['eval_std']:.1f} ({r['cpu_s']:.0f} s CPU)", flush=True
            )
    with open(args.out, "w") as out:
        json.dump({"command": "python scripts/sac_pendulum.py", "steps": args.steps, "runs": results}, out, indent=1)
    print("\n| buffer | " + " | ".join(f"seed {s}" for s in args.seeds) + " | mean |")
    print("|---|" + "---:|" * (len(args.seeds) + 1))
    for name in BUFFERS:
        values = [r["eval_mean"] for r in results if r["buffer"] == name]
        print(f"| {name} | " + " | ".join(f"{v:.1f}" for v in values) + f" | {np.mean(values):.1f} |")


if __name__ == "__main__":
    main()
