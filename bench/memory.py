"""The resident memory of one full buffer of reference transitions, in a fresh process:

    python -m bench.memory LAYOUT [--transitions 1000000]

LAYOUT is a replaycore kind (a short name of replaycore.SAMPLERS: uer, per, ...), optionally with "-notrack" (no state
keys), or "sb3". Prints one JSON line: RSS before building the buffer, after filling it, and the
process's peak. `python -m bench.compare_peers --memory` runs it once per layout.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from bench.peers import SB3, Replaycore
from bench.workload import fill, make_frames


REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def in_fresh_process(module: str, *args: str) -> dict:
    """The JSON object that ``python -m module args`` prints last, run in a new interpreter from
    the repository root: each memory measurement then sees only its own buffer's pages."""
    run = subprocess.run(
        [sys.executable, "-m", module, *args], check=True, capture_output=True, text=True, cwd=REPO_ROOT
    )
    return json.loads(run.stdout.splitlines()[-1])


def status_bytes(field: str) -> int:
    """VmRSS (now) or VmHWM (peak since exec) from /proc/self/status, in bytes."""
    with open("/proc/self/status") as lines:
        for line in lines:
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    return 0


def measure(layout: str, transitions: int) -> dict:
    frames = make_frames()
    before = status_bytes("VmRSS")
    if layout == "sb3":
        adapter = SB3(transitions)
    else:
        kind, _, option = layout.partition("-")
        adapter = Replaycore(kind, transitions, **({"track_states": False} if option == "notrack" else {}))
    # Chunks of 1,000 transitions (0.8 MB of input arrays) keep the harness's own arrays out
    # of the peak.
    fill(adapter.fill, transitions, frames, chunk=1_000)
    result = {
        "layout": layout,
        "rss_before": before,
        "rss_after": status_bytes("VmRSS"),
        "peak_rss": status_bytes("VmHWM"),
    }
    if hasattr(getattr(adapter, "buffer", None), "graph_size"):  # TER: what its graph holds
        result["graph_nodes"], result["graph_edges"] = adapter.buffer.graph_size
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("layout")
    parser.add_argument("--transitions", type=int, default=1_000_000)
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.layout, args.transitions)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
