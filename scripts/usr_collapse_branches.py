"""Side check for docs/reproduction.md: does USR's collapse on LavaCrossing hard follow its
divergence, or the other way round? Branches of one run, each changing one thing from one step.

python scripts/usr_collapse_branches.py trunk [--seed 0] [--at 200000] [--out OUT]
python scripts/usr_collapse_branches.py branch {unchanged,clamp,uer} [--seed 0] [--at 200000]
    [--steps 500000] [--out OUT]
python scripts/usr_collapse_branches.py plot [--seed 0] [--out OUT] [--figure PNG]
python scripts/usr_collapse_branches.py table [--seed 0] [--out OUT] [--run LABEL=RUN_DIR ...]

``trunk`` trains USR (the `cpu` protocol, lava-hard) from scratch to step ``--at``, where it
checkpoints everything a resumed run needs (network, optimiser, buffer, every random stream),
into OUT/trunk/usr/seed_<S>. Each ``branch`` copies that run and resumes it to ``--steps``
with one change from step ``--at`` on:

- ``unchanged``: none (a resumed run equals an uninterrupted one, so this is the grid's run
  again, and a check of the branching itself);
- ``clamp``: the target network's values clamped to +-the largest true return, as the probe's
  ``--clip-targets`` does from the start;
- ``uer``: sampling switched to UER. The checkpointed buffer's live transitions move, in order
  and with their global indices, into a UER buffer (its own random stream, seeded from the run's
  seed; the replay counters restart at zero).

Every branch runs under the probe's observer (scripts/usr_collapse_probe.py), so OUT/<branch>/
seed_<S>/probe.csv holds the windows from ``--at`` on, and metrics.csv the trunk's rows then
the branch's. ``plot`` draws the branches' evaluation returns, goal shares and mean |Q|;
``table`` prints them per 50k steps as a markdown table, for the branches and any other run
directory written with the probe's observer (``--run``: the controls).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import torch

import replaycore as rc
from replaycore.study.dqn import checkpoint
from replaycore.study.envs.minigrid_protocol import reached_goal
from replaycore.study.experiments.protocols import run_config

ENV = "lava-hard"
BRANCHES = ("unchanged", "clamp", "uer")
_PROBE = Path(__file__).with_name("usr_collapse_probe.py")


def _probe_module():
    spec = importlib.util.spec_from_file_location("usr_collapse_probe", _PROBE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def trunk_dir(out: Path, seed: int) -> Path:
    return out / "trunk" / "usr" / f"seed_{seed}"


def _config(buffer: str, steps: int, at: int):
    """The `cpu` protocol's config, checkpointing every ``at`` steps (so the trunk stops at a
    checkpoint; the cadence changes nothing a run does)."""
    if not 0 < at < steps:
        raise ValueError(f"at: expected a step between 0 and steps ({steps}), got {at}")
    return run_config("cpu", ENV, buffer, steps=steps).replace(checkpoint_every=at)


def trunk(out: Path, seed: int, at: int, steps: int, every: int) -> Path:
    """USR from scratch to step ``at``, checkpointed there; returns its run directory."""
    run_dir = trunk_dir(out, seed)
    shutil.rmtree(run_dir, ignore_errors=True)
    run_dir.mkdir(parents=True)
    config = _config("usr", steps, at)
    _probe_module().observed_train(ENV, "usr", seed, config, run_dir, every, stop_at_step=at)
    return run_dir


def _switch_buffer_to_uer(run_dir: Path, seed: int) -> None:
    """Rewrites the checkpointed buffer as a UER buffer holding the same live transitions under
    the same global indices: transitions that the ring has already evicted are stood in for by
    zeros, added first and evicted again by the live ones."""
    path = checkpoint.checkpoint_dir(run_dir) / checkpoint.BUFFER_FILE
    old = rc.load(path)
    new = rc.make_buffer(
        "uer",
        capacity=old.capacity,
        obs_shape=old.obs_shape,
        obs_dtype=old.obs_dtype,
        seed=int(np.random.SeedSequence([seed, 0x0E12]).generate_state(1)[0]),
        n_step=old.n_step,
        gamma=old.gamma,
    )
    filler = np.zeros(old.obs_shape, old.obs_dtype)
    for _ in range(old.oldest_index):
        new.add(filler, 0, 0.0, filler, False, True)
    live = old.get(np.arange(old.oldest_index, old.total_added))
    for i in range(len(live.reward)):
        new.add(
            live.obs[i],
            int(live.action[i]),
            float(live.reward[i]),
            live.next_obs[i],
            bool(live.terminated[i]),
            bool(live.truncated[i]),
        )
    if (new.oldest_index, new.total_added) != (old.oldest_index, old.total_added):
        raise AssertionError("the UER buffer's indices differ from the checkpoint's")
    new.save(path)


def branch(out: Path, name: str, seed: int, at: int, steps: int, every: int) -> Path:
    """Copies the trunk and resumes it to ``steps`` with the change ``name`` from ``at``."""
    source = trunk_dir(out, seed)
    if not checkpoint.has_checkpoint(source):
        raise ValueError(f"trunk: no checkpoint under {source}; run `trunk` first")
    state = checkpoint.load_state(source)
    if int(state["step"]) != at:
        raise ValueError(f"at: the trunk's checkpoint is at step {state['step']}, got {at}")
    run_dir = out / name / f"seed_{seed}"
    shutil.rmtree(run_dir, ignore_errors=True)
    shutil.copytree(source, run_dir, ignore=shutil.ignore_patterns("probe.csv"))
    buffer = "uer" if name == "uer" else "usr"
    config = _config(buffer, steps, at)
    record = {"branch": {"of": str(source), "at_step": at, "change": name}}
    if name == "uer":
        _switch_buffer_to_uer(run_dir, seed)
    # The branch's own record: the buffer it samples from and where it branched.
    (run_dir / "config.json").unlink()
    return _probe_module().observed_train(
        ENV, buffer, seed, config, run_dir, every, clip_targets=name == "clamp", extra_config=record
    )


WINDOW = 50_000  # the table's rows


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _full_windows(probe: list[dict[str, str]]) -> list[dict[str, str]]:
    """The probe's windows without a last one of a few updates (the run's final step opens a
    window of its own, one update long)."""
    if len(probe) < 3:
        return probe
    last = int(probe[-1]["updates"]) - int(probe[-2]["updates"])
    before = int(probe[-2]["updates"]) - int(probe[-3]["updates"])
    return probe[:-1] if last < before / 10 else probe


def _goal_share(episodes: list[dict[str, str]], starts: list[int], every: int) -> list[float]:
    """Per window (start, start + every]: the share of the episodes ending in it that reached
    the goal (``reached_goal``); NaN for a window where none ended."""
    shares = []
    for start in starts:
        returns = [float(r["return"]) for r in episodes if start < int(r["step"]) <= start + every]
        shares.append(float(np.mean([reached_goal(value) for value in returns])) if returns else float("nan"))
    return shares


def plot(out: Path, seed: int, every: int, path: Path | None = None) -> Path:
    """Evaluation return, the share of training episodes reaching the goal (per probe window of
    ``every`` steps) and the batches' mean |Q| of each branch from the branch step on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    figure, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for index, name in enumerate(BRANCHES):
        run_dir = out / name / f"seed_{seed}"
        if not (run_dir / "probe.csv").exists():
            continue
        metrics = _rows(run_dir / "metrics.csv")
        probe = _full_windows(_rows(run_dir / "probe.csv"))
        style = dict(color=f"C{index}", label=name)
        axes[0].plot([int(r["step"]) for r in metrics], [float(r["eval_return"]) for r in metrics], **style)
        steps = [int(r["from_step"]) for r in probe]
        axes[1].plot(steps, _goal_share(_rows(run_dir / "episodes.csv"), steps, every), **style)
        axes[2].plot(steps, [float(r["q_abs"]) for r in probe], **style)
    info = json.loads((out / BRANCHES[0] / f"seed_{seed}" / "config.json").read_text())
    at = info["branch"]["at_step"]
    titles = ("mean evaluation return", "training episodes reaching the goal", "mean |Q(s, a)| of the batch")
    for axis, title in zip(axes, titles):
        axis.axvline(at, color="black", linewidth=0.8)
        axis.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:.0f}k"))
        axis.set_title(title, fontsize="medium")
        axis.set_xlabel("environment step")
        axis.grid(alpha=0.3)
        axis.legend(fontsize="small")
    axes[2].set_yscale("log")
    figure.suptitle(f"USR on LavaCrossing hard, seed {seed}: branches from step {at:,}")
    figure.tight_layout()
    path = path or out / f"branches_seed_{seed}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def table(runs: dict[str, Path], start: int, end: int) -> str:
    """Per window of 50k steps from ``start`` to ``end``, for each run: the share of its
    training episodes that reach the goal (episodes.csv: a positive return), the mean of its
    evaluations in the window (metrics.csv, those at a step in (from, to]), and its batches'
    mean |Q|, largest |Q| and mean loss (probe.csv, the windows inside it)."""
    lines = [
        "| run | steps | training episodes reaching the goal | mean evaluation | mean \\|Q\\| | largest \\|Q\\| | loss |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for label, run_dir in runs.items():
        episodes, metrics, probe = (_rows(run_dir / name) for name in ("episodes.csv", "metrics.csv", "probe.csv"))
        for low in range(start, end, WINDOW):
            high = low + WINDOW
            evals = [float(r["eval_return"]) for r in metrics if low < int(r["step"]) <= high]
            windows = [r for r in probe if low <= int(r["from_step"]) < high]
            if not windows:
                continue
            (goal,) = _goal_share(episodes, [low], WINDOW)
            q_abs = np.mean([float(r["q_abs"]) for r in windows])
            q_max = max(float(r["q_max"]) for r in windows)
            loss = np.mean([float(r["loss"]) for r in windows])
            lines.append(
                f"| {label} | {low // 1000}k–{high // 1000}k | {goal:.2f} | {np.mean(evals):.1f} | "
                f"{q_abs:.2f} | {q_max:.2f} | {loss:.4f} |"
            )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("command", choices=("trunk", "branch", "plot", "table"))
    parser.add_argument("name", nargs="?", choices=BRANCHES, help="the branch (with `branch`)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--at", type=int, default=200_000, help="the branch step (default 200000)")
    parser.add_argument("--steps", type=int, default=500_000)
    parser.add_argument("--every", type=int, default=10_000, help="the probe's window (default 10000)")
    parser.add_argument("--out", type=Path, default=Path("results/diagnostics/usr-collapse/branches"))
    parser.add_argument("--figure", type=Path, help="with `plot`: where the figure goes")
    parser.add_argument(
        "--run",
        action="append",
        default=[],
        metavar="LABEL=RUN_DIR",
        help="with `table`: another run written with the probe's observer, from step 0 (repeatable)",
    )
    args = parser.parse_args()
    if args.command == "branch" and args.name is None:
        parser.error(f"branch: expected one of {', '.join(BRANCHES)}")
    torch.set_num_threads(1)
    if args.command == "trunk":
        print(trunk(args.out, args.seed, args.at, args.steps, args.every))
    elif args.command == "branch":
        print(branch(args.out, args.name, args.seed, args.at, args.steps, args.every))
    elif args.command == "plot":
        print(plot(args.out, args.seed, args.every, args.figure))
    else:
        branches = {name: args.out / name / f"seed_{args.seed}" for name in BRANCHES}
        print(table({k: v for k, v in branches.items() if (v / "probe.csv").exists()}, args.at, args.steps))
        others = dict(item.split("=", 1) for item in args.run)
        if others:
            print()
            print(table({label: Path(path) for label, path in others.items()}, 0, args.steps))


if __name__ == "__main__":
    main()
