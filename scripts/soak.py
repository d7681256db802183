"""Soak test: millions of adds with continuous sampling, checking invariants and memory.

For every buffer kind: a stream of episodes over a pool of MinAtar-sized observations is
added in batches of 100 (ends are terminal or truncated at random), and after each batch 25
batches of 32 are sampled and their priorities updated (DQN's one update per four steps).
Every --check-every adds the script checks that the live transitions' distinct state keys
equal `num_states`, that sampled indices are live, and records resident memory. After the
first wrap, RSS must stay within --rss-tolerance-mib of its value at the first check after
the wrap.

    python scripts/soak.py --adds 10000000 --capacity 10000 --out soak.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

import replaycore as rc
from replaycore.buffers.registry import NAMES


def rss_mib() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(name: str, adds: int, capacity: int, check_every: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    pool = rng.integers(0, 256, size=(4096, 10, 10, 4), dtype=np.uint8)
    buffer = rc.make_buffer(name, capacity=capacity, obs_shape=(10, 10, 4), seed=seed)
    chunk = 100
    state = int(rng.integers(len(pool)))
    checks = []
    started = time.perf_counter()
    for done in range(0, adds, chunk):
        states = np.empty(chunk + 1, np.int64)
        states[0] = state
        states[1:] = rng.integers(0, len(pool), size=chunk)
        ends = rng.random(chunk) < 0.02
        terminated = ends & (rng.random(chunk) < 0.5)
        truncated = ends & ~terminated
        obs_states = states[:-1].copy()
        # After an episode end the next step starts from a fresh reset observation.
        reset = np.flatnonzero(ends[:-1]) + 1
        obs_states[reset] = rng.integers(0, len(pool), size=len(reset))
        next_states = states[1:].copy()
        next_states[:-1][~ends[:-1]] = obs_states[1:][~ends[:-1]]
        buffer.add_batch(
            pool[obs_states],
            rng.integers(0, 3, size=chunk),
            np.zeros(chunk, np.float32),
            pool[next_states],
            terminated,
            truncated,
        )
        state = int(rng.integers(len(pool))) if ends[-1] else int(next_states[-1])
        for _ in range(chunk // 4):
            batch = buffer.sample(32)
            buffer.update_priorities(batch.index, rng.random(32))
        if (done + chunk) % check_every == 0:
            live = np.arange(buffer.oldest_index, buffer.total_added)
            distinct = len(np.unique(buffer.state_keys(live)))
            ok = distinct == buffer.num_states and batch.index.min() >= buffer.oldest_index
            checks.append(
                {
                    "adds": done + chunk,
                    "rss_mib": round(rss_mib(), 2),
                    "num_states": buffer.num_states,
                    "pooled_frames": buffer.pooled_frames,
                    "invariants_ok": bool(ok),
                }
            )
            if not ok:
                raise AssertionError(f"{name}: invariant broken after {done + chunk} adds: {checks[-1]}")
    return {
        "buffer": name,
        "adds": adds,
        "capacity": capacity,
        "seconds": round(time.perf_counter() - started, 1),
        "checks": checks,
    }


def rss_growth_after_wrap(result: dict) -> float:
    after_wrap = [c["rss_mib"] for c in result["checks"] if c["adds"] > 2 * result["capacity"]]
    return max(after_wrap) - after_wrap[0] if after_wrap else 0.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--adds", type=int, default=10_000_000)
    parser.add_argument("--capacity", type=int, default=10_000)
    parser.add_argument("--check-every", type=int, default=500_000)
    parser.add_argument("--buffers", default=",".join(NAMES), help=f"comma-separated (default: {','.join(NAMES)})")
    parser.add_argument("--rss-tolerance-mib", type=float, default=8.0)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    results, failed = [], False
    for name in args.buffers.split(","):
        result = soak(name, args.adds, args.capacity, args.check_every)
        result["rss_growth_after_wrap_mib"] = round(rss_growth_after_wrap(result), 2)
        result["rss_flat"] = result["rss_growth_after_wrap_mib"] <= args.rss_tolerance_mib
        failed |= not result["rss_flat"]
        results.append(result)
        print(
            f"{name}: {args.adds} adds in {result['seconds']} s, RSS growth after wrap "
            f"{result['rss_growth_after_wrap_mib']} MiB, invariants ok",
            flush=True,
        )
        if args.out:
            with open(args.out, "w") as out:
                json.dump(results, out, indent=1)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
