"""Dict observations, side by side: ``sample(256)`` and ``add`` on Fetch-sized dicts.

    python -m bench.dict_obs [--rounds 9] [--capacity 100000] [--kinds uer]
                             [--json bench/results/dict_obs.json]

The workload is the observation of a Fetch task (gymnasium-robotics' FetchReach and kin):
``observation`` 10 float32, ``achieved_goal`` 3 and ``desired_goal`` 3, actions float32
vectors of 4, episodes of 50 steps that end by their time limit (so every 50th ``next_obs`` is
an episode's last observation, not the next ``obs``). Every buffer is filled to capacity from
the same transition stream, and adds are steady-state: each one evicts.

Cases, every library in one process, timed with bench.timing's shuffled rounds (each round
times every case once, as the median per-call time of short blocks after a warm-up):

- ``sample.replaycore.<kind>``: the replaycore buffer built with ``obs_spec``, ``sample(256)``
  (a Batch whose ``obs``/``next_obs`` are dicts of numpy arrays);
- ``sample.replaycore-sb3.<kind>``: its SB3 class (``replaycore.sb3``) over the ``spaces.Dict``,
  ``sample(256)`` (SB3's ``DictReplayBufferSamples`` of CPU tensors);
- ``sample.sb3``: SB3's ``DictReplayBuffer``, ``sample(256)``;
- ``add.replaycore.<kind>``, ``add.replaycore-sb3.<kind>``, ``add.sb3``: one transition, in the
  form each API takes it (the SB3 classes: one env's rows and an ``infos`` list).

Ratios are taken inside each round (replaycore's case over SB3's); the table gives their median
over rounds and the spread.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
import warnings

import numpy as np

from bench.timing import args_runner, call_runner, machine, shuffled_rounds, summarise, time_blocks

CAPACITY = 100_000
BATCH = 256
EPISODE = 50
ACTION_DIM = 4
SPEC = {"observation": (10,), "achieved_goal": (3,), "desired_goal": (3,)}


def stream(n: int, seed: int = 0) -> dict:
    """n transitions of 50-step episodes: obs/next_obs dicts of (n, dim) float32 arrays, actions
    (n, 4), rewards (n,), terminated (never) and truncated (every 50th step)."""
    rng = np.random.default_rng(seed)
    episodes = -(-n // EPISODE)
    states = rng.normal(size=(episodes, EPISODE + 1, 10)).astype(np.float32)
    goals = rng.normal(size=(episodes, 1, 3)).astype(np.float32)

    def columns(steps):
        observation = states[:, steps].reshape(-1, 10)[:n]
        desired = np.broadcast_to(goals, (episodes, len(steps), 3)).reshape(-1, 3)[:n]
        return {"observation": observation, "achieved_goal": observation[:, :3].copy(), "desired_goal": desired.copy()}

    obs, next_obs = columns(np.arange(EPISODE)), columns(np.arange(1, EPISODE + 1))
    distance = np.linalg.norm(next_obs["achieved_goal"] - next_obs["desired_goal"], axis=1)
    return {
        "obs": obs,
        "next_obs": next_obs,
        "action": rng.uniform(-1, 1, (n, ACTION_DIM)).astype(np.float32),
        "reward": -(distance > 0.05).astype(np.float32),
        "terminated": np.zeros(n, bool),
        "truncated": np.arange(n) % EPISODE == EPISODE - 1,
    }


def rows(data: dict, i: int, j: int) -> dict:
    return {
        key: {k: v[i:j] for k, v in value.items()} if isinstance(value, dict) else value[i:j]
        for key, value in data.items()
    }


def spaces_of():
    from gymnasium import spaces

    observation_space = spaces.Dict({k: spaces.Box(-np.inf, np.inf, shape, np.float32) for k, shape in SPEC.items()})
    return observation_space, spaces.Box(-1, 1, (ACTION_DIM,), np.float32)


class Core:
    """replaycore's buffer with obs_spec."""

    def __init__(self, kind: str, capacity: int):
        import replaycore as rc

        spec = {k: (shape, np.float32) for k, shape in SPEC.items()}
        self.buffer = rc.make_buffer(
            kind, capacity=capacity, obs_spec=spec, action_shape=(ACTION_DIM,), action_dtype=np.float32, seed=0
        )

    def fill(self, data):
        self.buffer.add_batch(
            data["obs"], data["action"], data["reward"], data["next_obs"], data["terminated"], data["truncated"]
        )

    def add_args(self, data):
        n = len(data["action"])
        return [
            (
                {k: v[i] for k, v in data["obs"].items()},
                data["action"][i],
                float(data["reward"][i]),
                {k: v[i] for k, v in data["next_obs"].items()},
                False,
                bool(data["truncated"][i]),
            )
            for i in range(n)
        ]

    def add(self, *args):
        self.buffer.add(*args)

    def sample(self):
        return self.buffer.sample(BATCH)


class SB3Style:
    """An SB3 buffer over the Dict space, one env: SB3's DictReplayBuffer or a replaycore.sb3 class."""

    def __init__(self, cls, capacity: int, **options):
        import torch

        torch.set_num_threads(1)
        observation_space, action_space = spaces_of()
        self.buffer = cls(capacity, observation_space, action_space, device="cpu", n_envs=1, **options)
        self.add = self.buffer.add

    def add_args(self, data):
        n = len(data["action"])
        return [
            (
                {k: v[i : i + 1] for k, v in data["obs"].items()},
                {k: v[i : i + 1] for k, v in data["next_obs"].items()},
                data["action"][i : i + 1],
                data["reward"][i : i + 1],
                data["truncated"][i : i + 1],  # a time limit: done, and truncated in infos
                [{"TimeLimit.truncated": bool(data["truncated"][i])}],
            )
            for i in range(n)
        ]

    def fill(self, data):
        for args in self.add_args(data):
            self.add(*args)

    def sample(self):
        return self.buffer.sample(BATCH)


def build_cases(args):
    """(case name, runner, calls per block) for every library and operation."""
    from stable_baselines3.common.buffers import DictReplayBuffer

    from replaycore.sb3 import SB3_BUFFERS
    from replaycore.sb3.unupdated_priorities import UnupdatedPrioritiesWarning

    # The timed loops sample without training: a prioritized buffer's warning says so, once.
    warnings.filterwarnings("ignore", category=UnupdatedPrioritiesWarning)

    filling = stream(args.capacity, seed=0)
    adding = stream(4 * args.calls, seed=1)
    libraries = {}
    for kind in args.kinds:
        libraries[f"replaycore.{kind}"] = Core(kind, args.capacity)
        libraries[f"replaycore-sb3.{kind}"] = SB3Style(SB3_BUFFERS[kind], args.capacity, seed=0)
    libraries["sb3"] = SB3Style(DictReplayBuffer, args.capacity)
    cases = []
    for name, library in libraries.items():
        t0 = time.perf_counter()
        library.fill(filling)
        print(f"  built {name} (filled in {time.perf_counter() - t0:.1f} s)", flush=True)
        cases.append((f"add.{name}", args_runner(library.add, library.add_args(adding)), args.calls))
        cases.append((f"sample.{name}", call_runner(library.sample), args.calls // 4))
    return cases


def run(args):
    cases = build_cases(args)

    def measure(case):
        name, runner, calls = case
        blocks = time_blocks(runner, max(calls // args.blocks, 1), args.blocks, warmup_calls=args.warmup_calls)
        return statistics.median(blocks)

    times = shuffled_rounds(cases, args.rounds, measure)
    ratios = {}
    for op in ("sample", "add"):
        for name in times:
            if name.startswith(f"{op}.replaycore"):
                per_round = [mine / theirs for mine, theirs in zip(times[name], times[f"{op}.sb3"])]
                ratios[f"{name} / {op}.sb3"] = summarise(per_round)
    return {"times_us": {name: summarise(values) for name, values in times.items()}, "ratios": ratios}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--capacity", type=int, default=CAPACITY)
    parser.add_argument("--calls", type=int, default=2000, help="add calls per case and round (sample: a quarter)")
    parser.add_argument("--blocks", type=int, default=10, help="timed blocks per case and round")
    parser.add_argument("--warmup-calls", type=int, default=500, help="untimed calls before each case's blocks")
    parser.add_argument("--kinds", nargs="+", default=["uer"], help="replaycore samplers to time (default: uer)")
    parser.add_argument("--json", default="dict_obs.json", help="where to write the results")
    args = parser.parse_args(argv)
    result = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": machine(),
        "command": " ".join([os.path.basename(sys.executable), "-m", "bench.dict_obs", *sys.argv[1:]]),
        "workload": {"capacity": args.capacity, "spec": SPEC, "action_dim": ACTION_DIM, "batch": BATCH},
        "rounds": args.rounds,
    }
    print(json.dumps(result["machine"]))
    result.update(run(args))
    print(f"\n{'case':34s} {'median us':>10s} {'min':>9s} {'max':>9s}")
    for name, t in sorted(result["times_us"].items()):
        print(f"{name:34s} {t['median']:10.2f} {t['min']:9.2f} {t['max']:9.2f}")
    print(f"\n{'ratio (same-round times)':46s} {'median':>8s} {'min':>8s} {'max':>8s}")
    for label, r in result["ratios"].items():
        print(f"{label:46s} {r['median']:8.3f} {r['min']:8.3f} {r['max']:8.3f}")
    with open(args.json, "w") as out:
        json.dump(result, out, indent=1)
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
