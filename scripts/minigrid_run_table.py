"""One row per finished MiniGrid run: how it ended and whether it reached the goal.

    python scripts/minigrid_run_table.py results/timeout-terminal/lava-hard --threshold 300 --from-step 300000

Each row gives the run's protocol, buffer and seed; its late return (the mean of its last
evaluations, the statistic the claims test); its final and best mean evaluation return (with
the step of the best); the first step at which a mean evaluation reaches ``--threshold``
("never" if none did); and the share of its training episodes ending after ``--from-step`` that
reached the goal (``episodes.csv``; an episode reaches it exactly when its return is positive,
``reached_goal``). Rows come in the order of the protocol, then the buffer table, then the seed; runs
without a ``done.json`` are left out.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Sequence

import numpy as np

from replaycore.study.envs.minigrid_protocol import reached_goal
from replaycore.study.experiments.results import load_curves
from replaycore.study.experiments.summary import _buffer_rank, first_step_at, late_return


def goal_share(episodes_csv: Path, from_step: int) -> float:
    """The share of the episodes ending after ``from_step`` that reached the goal; NaN if none did."""
    with open(episodes_csv, newline="") as handle:
        rows = csv.DictReader(handle)
        reached = [reached_goal(float(row["return"])) for row in rows if int(row["step"]) > from_step]
    return float(np.mean(reached)) if reached else float("nan")


def _steps(step: int) -> str:
    return f"{step // 1000}k" if step % 1000 == 0 else f"{step:,}"


def table(roots: Sequence[Path], threshold: float, from_step: int) -> str:
    """The Markdown table of the finished runs under ``roots`` (see the module's docstring)."""
    curves = [c for root in roots for c in load_curves(root) if c.finished and c.run_dir is not None]
    if not curves:
        raise ValueError(
            f"roots: expected finished runs (config.json, metrics.csv, done.json) under {', '.join(map(str, roots))}"
        )
    curves.sort(key=lambda c: (str(c.settings.get("protocol", "")), _buffer_rank(c.buffer), c.seed))
    episodes = f"training episodes from {_steps(from_step)}" if from_step else "training episodes"
    lines = [
        f"| protocol | buffer | seed | late return | final evaluation | best evaluation (step) | first evaluation ≥ "
        f"{threshold:g} | {episodes} reaching the goal |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for c in curves:
        best = int(np.argmax(c.returns))
        first_step = first_step_at(c.steps, c.returns, threshold)
        first = "never" if first_step is None else _steps(first_step)
        assert c.run_dir is not None  # load_curves read the run from its folder
        share = goal_share(c.run_dir / "episodes.csv", from_step)
        share_text = "none ended" if np.isnan(share) else f"{100 * share:.1f} %"
        lines.append(
            f"| `{c.settings.get('protocol', '')}` | {c.buffer.upper()} | {c.seed} | {late_return(c.returns):.1f} | "
            f"{c.returns[-1]:.1f} | {c.returns[best]:.1f} ({_steps(int(c.steps[best]))}) | {first} | {share_text} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("roots", nargs="+", type=Path, help="results trees, or folders of runs inside one")
    parser.add_argument(
        "--threshold", type=float, default=300.0, help="the evaluation return counted as solved (default 300)"
    )
    parser.add_argument(
        "--from-step", type=int, default=0, help="count training episodes ending after this step (default 0)"
    )
    args = parser.parse_args()
    try:
        print(table(args.roots, args.threshold, args.from_step))
    except ValueError as error:
        parser.exit(2, f"error: {error}\n")


if __name__ == "__main__":
    main()
