"""HER sample(256) side by side: replaycore's HER (SB3 class and plain API, over several
samplers), SB3's HerReplayBuffer and cpprb's HindsightReplayBuffer, on Fetch-sized dicts.

    python -m bench.her [--rounds 7] [--capacity 100000] [--json bench/results/her.json]

Data: one stream of 50-step episodes (Fetch's length), observation 10 float32, achieved and
desired goals 3 float32, actions 4 float32, every buffer filled to capacity with the same
transitions (all episodes finished). Reward: Fetch's, ``-(|achieved - desired| > 0.05)``, vectorised.
Each sample is what the library's users call: SB3's and replaycore.sb3's ``sample(256)`` relabel
``int(0.8 * 256)`` rows (n_sampled_goal=4, "future"), recompute their rewards with one
``compute_reward`` call through the VecEnv and return torch tensors; replaycore's
``HindsightSampler.sample(256)`` does the same and returns numpy arrays. cpprb's relabels when
an episode ends (``on_episode_end`` stores the episode once with its goal and 4 more times with
future goals, their rewards computed then), so its ``sample`` only draws; it is listed for
reference, not as the same work. tianshou's HERReplayBuffer is not installed here.

Timing as in compare_peers.py: rounds that time every case once in a shuffled order, each as
the median per-call time of several blocks after a warm-up; the ratio to SB3 is computed per
round and the table reports its median over rounds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

import numpy as np

from bench.timing import call_runner, machine, round_ratio, shuffled_rounds, summarise, time_blocks

BATCH = 256
EPISODE = 50
OBS, GOAL, ACTION = 10, 3, 4
SAMPLERS = ("uer", "per", "usr", "ter")
TARGET = 1 / 5  # replaycore's sample at most a fifth of SB3's


def fetch_reward(achieved_goal, desired_goal, info=None):
    return -(np.linalg.norm(achieved_goal - desired_goal, axis=-1) > 0.05).astype(np.float32)


def make_goal_env():
    import gymnasium as gym
    from gymnasium import spaces

    class FetchSizedGoalEnv(gym.Env):
        observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, (OBS,), np.float32),
                "achieved_goal": spaces.Box(-np.inf, np.inf, (GOAL,), np.float32),
                "desired_goal": spaces.Box(-np.inf, np.inf, (GOAL,), np.float32),
            }
        )
        action_space = spaces.Box(-1, 1, (ACTION,), np.float32)

        def reset(self, *, seed=None, options=None):
            return self.observation_space.sample(), {}

        def step(self, action):
            return self.observation_space.sample(), 0.0, False, False, {}

        def compute_reward(self, achieved_goal, desired_goal, info):
            return fetch_reward(achieved_goal, desired_goal, info)

    return FetchSizedGoalEnv


def transitions(count, seed=0):
    """`count` steps of 50-step episodes as arrays: a slow random walk of the achieved goal."""
    rng = np.random.default_rng(seed)
    goal = np.cumsum(rng.normal(0, 0.02, (count + 1, GOAL)), axis=0).astype(np.float32)
    obs = rng.normal(0, 1, (count + 1, OBS)).astype(np.float32)
    desired = np.repeat(rng.normal(0, 0.1, (count // EPISODE + 1, GOAL)).astype(np.float32), EPISODE, axis=0)
    done = (np.arange(count) % EPISODE) == EPISODE - 1
    return {
        "obs": {"observation": obs[:-1], "achieved_goal": goal[:-1], "desired_goal": desired[:count]},
        "next_obs": {"observation": obs[1:], "achieved_goal": goal[1:], "desired_goal": desired[:count]},
        "action": rng.uniform(-1, 1, (count, ACTION)).astype(np.float32),
        "reward": fetch_reward(goal[1:], desired[:count]),
        "done": done,
    }


def sb3_style_fill(buffer, data):
    n = len(data["done"])
    for i in range(n):
        buffer.add(
            {k: v[i : i + 1] for k, v in data["obs"].items()},
            {k: v[i : i + 1] for k, v in data["next_obs"].items()},
            data["action"][i : i + 1],
            data["reward"][i : i + 1],
            data["done"][i : i + 1].astype(np.float32),
            [{}],
        )


def build_cases(capacity):
    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.her.her_replay_buffer import HerReplayBuffer as SB3Her

    import replaycore as rc
    from replaycore.sb3 import HerReplayBuffer

    env_class = make_goal_env()
    space, actions = env_class.observation_space, env_class.action_space
    data = transitions(capacity)
    cases, notes = [], {}

    sb3 = SB3Her(capacity, space, actions, DummyVecEnv([env_class]), device="cpu")
    sb3_style_fill(sb3, data)
    cases.append(("her.sb3", call_runner(sb3.sample, BATCH)))
    print("  built sb3", flush=True)

    for sampler in SAMPLERS:
        ours = HerReplayBuffer(
            capacity, space, actions, DummyVecEnv([env_class]), device="cpu", sampler=sampler, seed=0
        )
        terminated = data["done"]
        ours.replaycore_buffer.add_batch(
            data["obs"], data["action"], data["reward"], data["next_obs"], terminated, np.zeros_like(terminated)
        )
        cases.append((f"her.replaycore.{sampler}", call_runner(ours.sample, BATCH)))
        print(f"  built replaycore.sb3.HerReplayBuffer(sampler={sampler!r})", flush=True)

    spec = {key: (s.shape, np.float32) for key, s in space.spaces.items()}
    plain = rc.UniformReplay(capacity, obs_spec=spec, action_shape=(ACTION,), action_dtype=np.float32, seed=0)
    plain.add_batch(data["obs"], data["action"], data["reward"], data["next_obs"], data["done"])
    sampler = rc.HindsightSampler(plain, fetch_reward, n_sampled_goal=4, goal_selection_strategy="future")
    cases.append(("her_plain.replaycore.uer", call_runner(sampler.sample, BATCH)))

    try:
        import cpprb
    except ImportError as error:
        notes["cpprb"] = f"not installed ({error})"
    else:
        env_dict = {"obs": {"shape": OBS + GOAL}, "act": {"shape": ACTION}, "next_obs": {"shape": OBS + GOAL}}

        def reward(next_obs, act, goal):
            return fetch_reward(next_obs[:, OBS:], goal)

        # cpprb keeps the goal apart: a state is observation + achieved goal, 5 copies per step
        # (the original and 4 relabeled); its size counts stored copies.
        her = cpprb.HindsightReplayBuffer(
            capacity * 5,
            env_dict,
            max_episode_len=EPISODE,
            reward_func=reward,
            goal_func=lambda state: state[:, OBS:],
            goal_shape=(GOAL,),
            strategy="future",
            additional_goals=4,
            prioritized=False,
        )
        state = np.concatenate([data["obs"]["observation"], data["obs"]["achieved_goal"]], axis=1)
        next_state = np.concatenate([data["next_obs"]["observation"], data["next_obs"]["achieved_goal"]], axis=1)
        for start in range(0, capacity, EPISODE):
            end = start + EPISODE
            her.add(obs=state[start:end], act=data["action"][start:end], next_obs=next_state[start:end])
            her.on_episode_end(data["obs"]["desired_goal"][start])
        cases.append(("her.cpprb", call_runner(her.sample, BATCH)))
        print("  built cpprb", flush=True)
    notes["tianshou"] = "not installed"
    return cases, notes


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--capacity", type=int, default=100_000)
    parser.add_argument("--calls", type=int, default=400, help="calls per case and round")
    parser.add_argument("--blocks", type=int, default=5)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    if args.capacity % EPISODE:
        parser.error(f"--capacity: expected a multiple of the episode length {EPISODE}, got {args.capacity}")
    print(json.dumps(machine()), flush=True)
    print("building buffers ...", flush=True)
    cases, notes = build_cases(args.capacity)

    def measure(case):
        name, run = case
        return statistics.median(time_blocks(run, max(args.calls // args.blocks, 1), args.blocks, warmup_calls=50))

    times = shuffled_rounds(cases, args.rounds, measure)
    print(f"\n{'case':36} {'median us':>10} {'min':>9} {'max':>9}")
    for name in sorted(times):
        s = summarise(times[name])
        print(f"{name:36} {s['median']:10.1f} {s['min']:9.1f} {s['max']:9.1f}")
    ratios = {
        f"{name} / her.sb3": {**round_ratio(times[name], times["her.sb3"], TARGET), "numerator": name}
        for name in sorted(times)
        if name != "her.sb3"
    }
    print(f"\n{'ratio':44} {'median':>8} {'min':>8} {'max':>8}  {'speed-up':>8}")
    for label, r in ratios.items():
        print(f"{label:44} {r['median']:8.3f} {r['min']:8.3f} {r['max']:8.3f}  {1 / r['median']:7.1f}x")
    for name, note in notes.items():
        print(f"{name}: {note}")
    result = {
        "machine": machine(),
        "settings": vars(args),
        "times": {k: summarise(v) for k, v in times.items()},
        "ratios": ratios,
        "notes": notes,
    }
    if args.json:
        with open(args.json, "w") as out:
            json.dump(result, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
