"""The timing loop the side-by-side benchmarks share (compare_peers, atari, in_training_loop):
runners that time m calls of one operation, blocks of them after a warm-up, rounds in a shuffled
order, ratios taken inside a round, and the record of the machine the times were taken on.

A ratio of two cases is computed from the same round's times, so a slow drift of a shared
machine cancels out of it; tables report the median over rounds and the spread (min-max).
"""

from __future__ import annotations

import itertools
import os
import platform
import random
import statistics
import time
from importlib import metadata


def call_runner(fn, *args):
    """run(m) -> seconds for m calls of fn(*args)."""

    def run(m):
        repeat = itertools.repeat(None, m)
        t0 = time.perf_counter()
        for _ in repeat:
            fn(*args)
        return time.perf_counter() - t0

    return run


def args_runner(fn, arg_list):
    """run(m) -> seconds for m calls fn(*arg_list[i]), walking through arg_list cyclically."""
    position = [0]

    def run(m):
        i = position[0]
        if i + m > len(arg_list):
            i = 0
        block = arg_list[i : i + m]
        t0 = time.perf_counter()
        for a in block:
            fn(*a)
        elapsed = time.perf_counter() - t0
        position[0] = i + m
        return elapsed

    return run


def time_blocks(run, calls_per_block, blocks, per_call_divisor=1, warmup_calls=0):
    """Per-call microseconds of each of `blocks` blocks, after `warmup_calls` untimed calls (at
    least one block's worth)."""
    run(max(warmup_calls, calls_per_block))
    return [run(calls_per_block) / calls_per_block / per_call_divisor * 1e6 for _ in range(blocks)]


def summarise(values):
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "rounds": values}


def shuffled_rounds(cases, rounds, measure, seed=0):
    """{case name: one time per round}. Every round measures each case once (``measure(case)``
    -> µs; ``case[0]`` is its name) in an order shuffled afresh from one seeded generator, so a
    slow drift of the machine spreads over all cases instead of landing on the last ones."""
    times = {case[0]: [] for case in cases}
    order = random.Random(seed)
    for r in range(rounds):
        shuffled = cases[:]
        order.shuffle(shuffled)
        for case in shuffled:
            times[case[0]].append(measure(case))
        print(f"  round {r + 1}/{rounds} done", flush=True)
    return times


def round_ratio(numerator, denominator, bound):
    """The summary of the per-round ratios of two cases' times (same-round pairs), with its target."""
    s = summarise([n / d for n, d in zip(numerator, denominator)])
    return {**s, "target": bound, "met": s["median"] <= bound}


def machine():
    """The CPU model, the core count, Python's version and those of the libraries timed."""
    model = platform.processor()
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next(line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    versions = {}
    for package in ("replaycore", "numpy", "stable-baselines3", "cpprb", "tianshou", "torchrl", "torch"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            pass
    return {"cpu": model, "nproc": os.cpu_count(), "python": platform.python_version(), "versions": versions}
