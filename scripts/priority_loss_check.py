"""Side check for docs/reproduction.md: how much each buffer's weighted loss carries, and how
TER's batch splits it between its searched rows and its PER rows.

python scripts/priority_loss_check.py [--steps 60000] [--protocols cpu,cpu-schaul] [--envs breakout,lava-hard]
    [--out results/reports/priority-loss-check.json]

Trains UER, PER and TER (seed 0) for ``--steps`` environment steps under each protocol, and
records every update's importance-weighted Huber loss, the loss DQN minimises: the batch mean
of w_i * huber(delta_i). For TER the sum over its searched rows (the batch's first
B - round(B * mix_ratio) rows, weight 1) and over its PER rows are kept apart. Prints, per
(protocol, env, buffer), the mean weighted loss over the second half of the updates, its ratio
to UER's, and TER's searched share of the loss; writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import torch

from replaycore.study.dqn import train
from replaycore.study.dqn.agent import DQNAgent
from replaycore.study.experiments.protocols import config_for


def huber(delta: np.ndarray, threshold: float) -> np.ndarray:
    small = np.abs(delta) <= threshold
    return np.where(small, 0.5 * delta**2, threshold * (np.abs(delta) - 0.5 * threshold))


def measure(protocol: str, env: str, buffer: str, steps: int) -> dict[str, float]:
    config = config_for(protocol, env, buffer).replace(total_steps=steps, checkpoint_every=None)
    searched_rows = None
    if buffer == "ter":
        mix = config.buffer_options["ter"]["mix_ratio"]
        searched_rows = config.batch_size - math.floor(config.batch_size * mix + 0.5)  # the core's llround
    losses: list[float] = []
    searched_share: list[float] = []
    update = DQNAgent.update

    def recording_update(agent: DQNAgent, batch):
        result = update(agent, batch)
        elementwise = np.asarray(batch.weight, np.float64) * huber(result.td_error, config.huber_delta)
        losses.append(float(elementwise.mean()))
        if searched_rows is not None and elementwise.sum() > 0:
            searched_share.append(float(elementwise[:searched_rows].sum() / elementwise.sum()))
        return result

    DQNAgent.update = recording_update  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as out:
            train(env, buffer, config, out_dir=Path(out), seed=0, progress=False)
    finally:
        DQNAgent.update = update  # type: ignore[method-assign]
    half = len(losses) // 2
    row = {"updates": len(losses), "weighted_loss": float(np.mean(losses[half:]))}
    if searched_share:
        row["searched_share"] = float(np.mean(searched_share[len(searched_share) // 2 :]))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--protocols", default="cpu")
    parser.add_argument("--envs", default="breakout,lava-hard")
    parser.add_argument("--out", type=Path, default=Path("results/reports/priority-loss-check.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for protocol in args.protocols.split(","):
        for env in args.envs.split(","):
            uer = None
            for buffer in ("uer", "per", "ter"):  # the check's chosen buffers (the docstring's), not every sampler
                if buffer == "uer" and protocol != "cpu" and "cpu" in args.protocols.split(","):
                    uer = next(r for r in rows if r["env"] == env and r["buffer"] == "uer")["weighted_loss"]
                    continue  # UER is the same run under every protocol
                row = {"protocol": protocol, "env": env, "buffer": buffer, "steps": args.steps}
                row.update(measure(protocol, env, buffer, args.steps))
                if buffer == "uer":
                    uer = row["weighted_loss"]
                row["ratio_to_uer"] = row["weighted_loss"] / uer if uer else float("nan")
                rows.append(row)
                share = f", searched share {row['searched_share']:.2f}" if "searched_share" in row else ""
                print(
                    f"{protocol:10s} {env:12s} {buffer:4s} weighted loss {row['weighted_loss']:.3g} "
                    f"({row['ratio_to_uer']:.3g} x UER){share}",
                    flush=True,
                )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
