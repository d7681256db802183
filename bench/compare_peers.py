"""Side-by-side timing of replaycore and every installed peer on the same data.

    python -m bench.compare_peers [--rounds 9] [--json bench/results/compare_peers.json]
                                  [--n-step 3] [--scaling] [--memory]

Every library gets the same reference workload (bench/workload.py): a buffer of capacity 100,000
filled to capacity from one transition stream, then steady-state adds (each one evicts) and
samples of 32. Timing: each round times every case once, in a shuffled order, as the median
per-call time of several short blocks of calls; a ratio is computed inside each round from
that round's times, and the table reports the median ratio over rounds and its spread
(min-max). Absolute times drift on a shared machine; the ratios are what the targets bound.
Before its blocks, each case makes --warmup-calls untimed calls (4,000, the same for every
library): the other cases' buffers, several hundred MB, push a buffer's lines out of the caches,
and replaycore's sample needs up to about 4,000 calls to come back to its steady time
(docs/benchmarks.md, *Warm-up*); --warmup-calls 0 times mostly that re-warm.

--n-step   the n of the n-step cases (default 3; 0 skips them): sample(32) of every replaycore
           buffer built with n_step=n (nstep.replaycore.<kind>, against its sample.replaycore.<kind>),
           cpprb's Nstep option and SB3's NStepReplayBuffer (nstep.cpprb, nstep.sb3).
--action-dim  the size of the continuous-action cases (default 6, HalfCheetah's; 0 skips them):
           sample(32) of replaycore's uer and usr with float32 actions of that size
           (cont.replaycore.<kind>, against its sample.replaycore.<kind>), and of SB3 and cpprb
           with the same actions (cont.sb3, cont.cpprb).
--scaling  the index-only cases (16-byte observations): sample time at capacity 10^7 / 10^5, each
           buffer in its steady state: blocks of 4,000 calls after a 4,000-call warm-up. After
           the other buffers' blocks a 10^7 buffer needs about 2,000 calls to warm up;
           --scaling-calls 200 --scaling-blocks 10 times mostly that transient.
--memory   peak RSS of a full 1,000,000-transition buffer (one bench.memory process per layout).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

from bench.memory import in_fresh_process
from bench.peers import PEERS, Replaycore
from bench.timing import args_runner, call_runner, machine, round_ratio, shuffled_rounds, summarise, time_blocks
from replaycore.buffers.registry import NAMES, make_buffer
from bench.workload import (
    BATCH,
    CAPACITY,
    INDEX_OBS_SHAPE,
    OBS_SHAPE,
    Stream,
    fill,
    make_frames,
    with_continuous_actions,
)

KINDS = NAMES  # every sampler of the table (replaycore.buffers.registry.SAMPLERS)
# The samplers whose update_priorities does work, as their buffers (with defaults) say.
PRIORITY_KINDS = tuple(k for k in KINDS if make_buffer(k, capacity=2, obs_shape=(1,)).priorities is not None)
N_STEP_PEERS = ("cpprb", "sb3")  # peers with n-step returns (their adapters take n_step)
CONTINUOUS_KINDS = ("uer", "usr")  # a chosen subset: the samplers a continuous-control user picks (usar refuses)
CONTINUOUS_PEERS = ("cpprb", "sb3")  # peers whose adapters take action_dim

# name: (numerator case, denominator case or "fastest peer <op>", bound, what it checks)
TARGETS = [
    ("add.uer / fastest peer add", "add.replaycore.uer", "peer:add", 0.5),
    ("add.usr / fastest peer add", "add.replaycore.usr", "peer:add", 0.75),
    ("add.usar / fastest peer add", "add.replaycore.usar", "peer:add", 0.75),
    ("add.ter / fastest peer add", "add.replaycore.ter", "peer:add", 0.75),
    *[
        (f"add_batch8.{k} per transition / add.{k}", f"add_batch8.replaycore.{k}", f"add.replaycore.{k}", 0.25)
        for k in KINDS
    ],
    ("sample.uer / fastest peer sample", "sample.replaycore.uer", "peer:sample", 0.2),
    ("per.sample+update / fastest peer", "per.replaycore.per", "peer:per", 0.2),
    ("sample.usr / sample.uer", "sample.replaycore.usr", "sample.replaycore.uer", 2.0),
    ("sample.usar / sample.uer", "sample.replaycore.usar", "sample.replaycore.uer", 2.0),
    ("sample.ter / sample.uer", "sample.replaycore.ter", "sample.replaycore.uer", 3.0),
    *[(f"nstep.{k} / sample.{k}", f"nstep.replaycore.{k}", f"sample.replaycore.{k}", 1.5) for k in KINDS],
    ("nstep.uer / fastest peer nstep", "nstep.replaycore.uer", "peer:nstep", 0.2),
    *[(f"cont.{k} / sample.{k}", f"cont.replaycore.{k}", f"sample.replaycore.{k}", 1.5) for k in CONTINUOUS_KINDS],
    ("cont.uer / fastest peer cont", "cont.replaycore.uer", "peer:cont", 0.2),
]


# -- the main comparison -----------------------------------------------------------------
def build_cases(args, frames):
    """(case name, run, divisor, calls per block) for every library and operation."""
    cases = []
    add_chunk_len = 4 * args.calls

    def new_stream_chunk(seed):
        return Stream(frames, seed=seed).chunk(add_chunk_len)

    # replaycore, every buffer
    for kind in KINDS:
        rc = Replaycore(kind, args.capacity)
        fill(rc.fill, args.capacity, frames)
        chunk = new_stream_chunk(2)
        cases.append((f"add.replaycore.{kind}", args_runner(rc.add, rc.add_args(chunk)), 1, args.calls))
        batch_args = rc.batch_args(chunk, 8)
        cases.append((f"add_batch8.replaycore.{kind}", args_runner(rc.add_batch, batch_args), 8, args.calls // 8))
        cases.append((f"sample.replaycore.{kind}", call_runner(rc.sample), 1, args.calls))
        if kind in PRIORITY_KINDS:
            td = np.random.default_rng(0).random(BATCH)
            cases.append((f"{kind}.replaycore.{kind}", call_runner(rc.sample_and_update, td), 1, args.calls))
        if args.n_step:
            n_step = Replaycore(kind, args.capacity, n_step=args.n_step)
            fill(n_step.fill, args.capacity, frames)
            cases.append((f"nstep.replaycore.{kind}", call_runner(n_step.sample), 1, args.calls))
        if args.action_dim and kind in CONTINUOUS_KINDS:
            continuous = Replaycore(kind, args.capacity, action_dim=args.action_dim)
            fill_continuous(continuous, args, frames)
            cases.append((f"cont.replaycore.{kind}", call_runner(continuous.sample), 1, args.calls))
        print(f"  built replaycore.{kind}", flush=True)

    available, unavailable = [], {}
    for name, cls in PEERS.items():
        if args.peers and name not in args.peers:
            continue
        for prioritized in (False, True):
            if prioritized and name == "sb3":
                continue  # SB3 has no prioritized buffer
            try:
                peer = cls(args.capacity, prioritized=prioritized) if name != "sb3" else cls(args.capacity)
            except ImportError as error:
                print(f"  {name}: not installed ({error})", flush=True)
                break
            except RuntimeError as error:  # e.g. torchrl's C++ segment trees missing for this torch
                print(f"  {name} {'prioritized' if prioritized else 'uniform'}: unavailable ({error})", flush=True)
                unavailable[f"{name}{'.per' if prioritized else ''}"] = str(error)
                continue
            t0 = time.perf_counter()
            fill(peer.fill, args.capacity, frames)
            print(f"  built {peer.name} (filled in {time.perf_counter() - t0:.1f} s)", flush=True)
            # Peers are slower: fewer calls per block keeps the run short.
            calls = max(args.calls // 4, 50)
            if prioritized:
                td = np.random.default_rng(0).random(BATCH)
                cases.append((f"per.{name}", call_runner(peer.sample_and_update, td), 1, calls))
            else:
                available.append(name)
                cases.append((f"add.{name}", args_runner(peer.add, peer.add_args(new_stream_chunk(2))), 1, calls))
                cases.append((f"sample.{name}", call_runner(peer.sample), 1, calls))
                if args.n_step and name in N_STEP_PEERS:
                    n_step = cls(args.capacity, n_step=args.n_step)
                    fill(n_step.fill, args.capacity, frames)
                    cases.append((f"nstep.{name}", call_runner(n_step.sample), 1, calls))
                    print(f"  built {name} with n-step returns", flush=True)
                if args.action_dim and name in CONTINUOUS_PEERS:
                    continuous = cls(args.capacity, action_dim=args.action_dim)
                    fill_continuous(continuous, args, frames)
                    cases.append((f"cont.{name}", call_runner(continuous.sample), 1, calls))
                    print(f"  built {name} with continuous actions", flush=True)
    return cases, available, unavailable


def fill_continuous(adapter, args, frames):
    fill(lambda chunk: adapter.fill(with_continuous_actions(chunk, args.action_dim)), args.capacity, frames)


def resolve(ref, times_by_round, round_index):
    """The time of case `ref` in one round; 'peer:<op>' means the fastest peer (by median)."""
    if ref.startswith("peer:"):
        op = ref[5:]
        peers = [c for c in times_by_round if c.split(".")[0] == op and c.split(".")[1] != "replaycore"]
        if not peers:
            return None, None
        best = min(peers, key=lambda c: statistics.median(times_by_round[c]))
        return best, times_by_round[best][round_index]
    return ref, times_by_round[ref][round_index]


def compare(args):
    frames = make_frames()
    print("building buffers ...", flush=True)
    cases, available, unavailable = build_cases(args, frames)
    names = sorted(name for name, *_ in cases)
    unknown = sorted(set(args.trace or ()) - set(names))
    if unknown:
        raise ValueError(f"--trace: no case named {', '.join(unknown)}; the cases are {', '.join(names)}")
    traces = {name: [] for name in args.trace or ()}

    def measure(case):
        name, run, divisor, calls = case
        blocks = time_blocks(
            run, max(calls // args.blocks, 1), args.blocks, divisor, warmup_calls=args.warmup_calls // divisor
        )
        if name in traces:
            traces[name].append(blocks)
        return statistics.median(blocks)

    times = shuffled_rounds(cases, args.rounds, measure)
    ratios = {}
    for label, num, den, bound in TARGETS:
        if num not in times:
            continue
        ref_name, _ = resolve(den, times, 0)
        if ref_name is None:
            continue
        ratios[label] = {**round_ratio(times[num], times[ref_name], bound), "numerator": num, "denominator": ref_name}
    return {
        "times_us": {k: summarise(v) for k, v in times.items()},
        "ratios": ratios,
        "peers": available,
        "unavailable": unavailable,
        "warmup_calls": args.warmup_calls,
        "traces": traces,
    }


# -- index-only scaling ------------------------------------------------------------------
def scaling(args):
    frames = make_frames(INDEX_OBS_SHAPE)
    buffers = {}
    for capacity in (100_000, args.scaling_capacity):
        for kind in ("uer", "per", "usr"):
            rc = Replaycore(kind, capacity, obs_shape=INDEX_OBS_SHAPE)
            t0 = time.perf_counter()
            fill(rc.fill, capacity, frames, chunk=100_000)
            print(f"  built replaycore.{kind} capacity {capacity:,} in {time.perf_counter() - t0:.1f} s", flush=True)
            buffers[(kind, capacity)] = rc
    cases = [(f"sample.{k}.{c}", call_runner(rc.sample)) for (k, c), rc in buffers.items()]

    def measure(case):
        return statistics.median(time_blocks(case[1], args.scaling_calls, args.scaling_blocks))

    times = shuffled_rounds(cases, args.rounds, measure, seed=1)
    ratios = {}
    big = args.scaling_capacity
    for kind in ("uer", "per", "usr"):
        ratios[f"scaling.sample.{kind} {big:.0e} / 1e5"] = round_ratio(
            times[f"sample.{kind}.{big}"], times[f"sample.{kind}.100000"], 2.0
        )
    return {
        "times_us": {k: summarise(v) for k, v in times.items()},
        "ratios": ratios,
        "calls_per_block": args.scaling_calls,
        "blocks": args.scaling_blocks,
    }


# -- memory --------------------------------------------------------------------------------
def memory(args):
    n = 1_000_000
    floor = n * int(np.prod(OBS_SHAPE)) + n * (8 + 4 + 1 + 1)  # obs once + action, reward, terminated, truncated
    out = {"transitions": n, "floor_bytes": floor, "bound_bytes": int(1.15 * floor), "layouts": []}
    for layout in ("uer-notrack", "uer", "per-notrack", "per", "usr", "ter", "sb3"):
        # Chosen layouts, not every sampler (bench.memory builds each by name). One fresh
        # process per layout, so each measures its own buffer's resident memory.
        result = in_fresh_process("bench.memory", layout, "--transitions", str(n))
        result["buffer_bytes"] = result["rss_after"] - result["rss_before"]
        result["peak_minus_before"] = result["peak_rss"] - result["rss_before"]
        result["ratio_to_floor"] = result["peak_minus_before"] / floor
        out["layouts"].append(result)
        graph = (
            f", graph of {result['graph_nodes']:,} nodes and {result['graph_edges']:,} edges"
            if "graph_edges" in result
            else ""
        )
        print(
            f"  {layout}: {result['peak_minus_before'] / 1e6:.0f} MB over the interpreter "
            f"({result['ratio_to_floor']:.3f} x floor), peak RSS {result['peak_rss'] / 1e6:.0f} MB{graph}",
            flush=True,
        )
    return out


# -- report --------------------------------------------------------------------------------
def print_table(title, ratios):
    print(f"\n{title}")
    print(f"{'ratio':46s} {'median':>8s} {'min':>8s} {'max':>8s} {'target':>7s}  met")
    for label, r in ratios.items():
        print(
            f"{label:46s} {r['median']:8.3f} {r['min']:8.3f} {r['max']:8.3f} {r['target']:7.2f}  "
            f"{'yes' if r['met'] else 'NO'}" + (f"  (vs {r['denominator']})" if "denominator" in r else "")
        )


def print_traces(traces):
    """Each traced case's block times in order (median over rounds): a warm-up shows as a falling row."""
    for name, rounds in traces.items():
        print(f"\n{name}, µs per call of each block in order (median over rounds):")
        print(" ".join(f"{statistics.median(block):.2f}" for block in zip(*rounds)))


def print_times(times):
    print(f"\n{'case':34s} {'median us':>10s} {'min':>9s} {'max':>9s}")
    for name, t in sorted(times.items()):
        print(f"{name:34s} {t['median']:10.2f} {t['min']:9.2f} {t['max']:9.2f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--capacity", type=int, default=CAPACITY, help="of the main comparison's buffers")
    parser.add_argument("--calls", type=int, default=2000, help="replaycore calls per case and round")
    parser.add_argument("--blocks", type=int, default=10, help="timed blocks per case and round")
    parser.add_argument(
        "--warmup-calls",
        type=int,
        default=4000,
        help="untimed calls of each case before its blocks, in every round (add_batch8: "
        "this many rows); 0: one block only",
    )
    parser.add_argument("--n-step", type=int, default=3, help="n of the n-step sample cases; 0 skips them")
    parser.add_argument(
        "--action-dim", type=int, default=6, help="size of the continuous actions of the cont cases; 0 skips them"
    )
    parser.add_argument("--peers", nargs="*", help="only these peers (default: every installed one)")
    parser.add_argument(
        "--trace",
        nargs="*",
        metavar="CASE",
        help="keep and print these cases' block times in order, e.g. sample.replaycore.uer",
    )
    parser.add_argument("--json", default="compare_peers.json", help="where to write the results")
    parser.add_argument("--no-compare", action="store_true", help="skip the main comparison")
    parser.add_argument("--scaling", action="store_true")
    parser.add_argument("--scaling-capacity", type=int, default=10_000_000)
    parser.add_argument(
        "--scaling-calls", type=int, default=4000, help="calls per timed block (and in the warm-up block) in --scaling"
    )
    parser.add_argument("--scaling-blocks", type=int, default=5, help="timed blocks per case and round in --scaling")
    parser.add_argument("--memory", action="store_true")
    args = parser.parse_args(argv)

    result = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": machine(),
        "command": " ".join([os.path.basename(sys.executable), *sys.argv]),
        "workload": {
            "capacity": args.capacity,
            "obs_shape": OBS_SHAPE,
            "batch": BATCH,
            "rounds": args.rounds,
            "n_step": args.n_step,
            "action_dim": args.action_dim,
        },
    }
    print(json.dumps(result["machine"]))
    if not args.no_compare:
        result["compare"] = compare(args)
        print_times(result["compare"]["times_us"])
        print_traces(result["compare"]["traces"])
        print_table("Targets (median ratio over rounds, same-round times)", result["compare"]["ratios"])
    if args.scaling:
        print("\nscaling (index only, 16-byte observations) ...", flush=True)
        result["scaling"] = scaling(args)
        print_times(result["scaling"]["times_us"])
        print_table("Scaling", result["scaling"]["ratios"])
    if args.memory:
        print("\nmemory (1,000,000 transitions) ...", flush=True)
        result["memory"] = memory(args)
    with open(args.json, "w") as out:
        json.dump(result, out, indent=1)
    print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
