"""SAC + HER on FetchReach with replaycore's HerReplayBuffer against SB3's own, at equal steps.

    python scripts/her_fetchreach.py [--steps 5000] [--seeds 0 1 2] [--buffers sb3 uer usr]
        [--eval-every 500] [--eval-episodes 10] [--jobs 2]
        [--out results/her-fetchreach] [--figure docs/figures/her/fetchreach.png]

Needs the ``goals`` extra (gymnasium-robotics with mujoco). Each run trains SB3's SAC on
``FetchReach-v4`` (RL Zoo's FetchReach settings: learning rate 1e-3, gamma 0.95, batch 256,
networks 64x64 with one critic, updates from step 1,000, observations normalised by SB3's
``VecNormalize``; no time feature) with one hindsight buffer, ``n_sampled_goal=4`` and the ``"future"`` strategy:

* ``sb3``: SB3's ``HerReplayBuffer``;
* ``uer``: ``replaycore.sb3.HerReplayBuffer(sampler="uer")``, uniform, as SB3's;
* ``usr``: ``replaycore.sb3.HerReplayBuffer(sampler="usr")``, HER over uniform state replay,
  an extension beyond the thesis. Its states are keyed on the achieved goal (the gripper's
  position) rounded by a 3-d random projection to 2 decimals (about centimetre cells); with
  the default 6 decimals nearly every continuous observation would be a state of its own.

Every ``--eval-every`` steps (and at step 0) the deterministic policy runs ``--eval-episodes``
episodes on a separate env with fixed reset seeds; the success rate is the fraction whose last
step has ``info["is_success"]``. Each run writes ``<out>/<buffer>/seed_<n>.csv`` (``step``,
``success_rate``, ``mean_return``) and ``<out>/<buffer>/seed_<n>.json`` (settings, CPU seconds);
a finished run is skipped when the command is run again. The figure draws the mean success
rate over seeds with the range of the seeds shaded. ``--plot-only`` redraws it from ``<out>``.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ENV_ID = "FetchReach-v4"
BUFFERS = ("sb3", "uer", "usr")
LABELS = {
    "sb3": "SB3 HerReplayBuffer",
    "uer": "replaycore HER, sampler='uer'",
    "usr": "replaycore HER, sampler='usr' (extension beyond the thesis)",
}
SAC_SETTINGS = {
    "learning_rate": 1e-3,
    "gamma": 0.95,
    "batch_size": 256,
    "learning_starts": 1_000,
    "policy_kwargs": {"net_arch": [64, 64], "n_critics": 1},
}
HER_SETTINGS = {"n_sampled_goal": 4, "goal_selection_strategy": "future"}
EVAL_SEED = 10_000  # the evaluation env's reset seeds: EVAL_SEED, EVAL_SEED + 1, ...


def make_env():
    import gymnasium as gym

    try:
        import gymnasium_robotics
    except ImportError as error:
        raise ImportError(f"{ENV_ID} needs gymnasium-robotics and mujoco: pip install 'replaycore[goals]'") from error
    gym.register_envs(gymnasium_robotics)
    return gym.make(ENV_ID)


def buffer_settings(buffer: str, seed: int) -> tuple[type, dict]:
    """The replay buffer class and its keywords for one run."""
    if buffer == "sb3":
        from stable_baselines3 import HerReplayBuffer

        return HerReplayBuffer, dict(HER_SETTINGS)
    import replaycore as rc
    from replaycore.sb3 import HerReplayBuffer

    kwargs = dict(HER_SETTINGS, sampler=buffer)
    if buffer == "usr":
        kwargs.update(state_keys=["achieved_goal"], encoder=rc.RandomProjection(dim=3, decimals=2, seed=seed))
    return HerReplayBuffer, kwargs


def evaluate(model, env, normalizer, episodes: int) -> tuple[float, float]:
    """Success rate and mean return of the deterministic policy over ``episodes`` seeded episodes,
    its observations normalised by the training env's ``VecNormalize`` statistics."""
    successes, returns = [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + episode)
        total, done, info = 0.0, False, {}
        while not done:
            action, _ = model.predict(normalizer.normalize_obs(obs), deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
        successes.append(float(info.get("is_success", 0.0)))
        returns.append(total)
    return float(np.mean(successes)), float(np.mean(returns))


def run(buffer: str, seed: int, steps: int, eval_every: int, eval_episodes: int, out: Path) -> Path:
    """Trains one run and writes its curve; returns the CSV's path."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    curve_path = out / buffer / f"seed_{seed}.csv"
    info_path = curve_path.with_suffix(".json")
    if info_path.exists() and curve_path.exists():
        return curve_path
    curve_path.parent.mkdir(parents=True, exist_ok=True)
    buffer_class, buffer_kwargs = buffer_settings(buffer, seed)
    train_env = VecNormalize(DummyVecEnv([make_env]), norm_obs=True, norm_reward=False)
    model = SAC(
        "MultiInputPolicy",
        train_env,
        buffer_size=max(steps, 1),
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=buffer_kwargs,
        seed=seed,
        device="cpu",
        **SAC_SETTINGS,
    )
    eval_env = make_env()
    rows = [(0, *evaluate(model, eval_env, train_env, eval_episodes))]

    class Evaluation(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                rows.append((self.num_timesteps, *evaluate(model, eval_env, train_env, eval_episodes)))
            return True

    start = time.process_time()
    model.learn(steps, callback=Evaluation())
    cpu_s = time.process_time() - start
    with open(curve_path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["step", "success_rate", "mean_return"])
        writer.writerows((step, f"{rate:.4f}", f"{ret:.3f}") for step, rate, ret in rows)
    settings = {
        "env": ENV_ID,
        "buffer": buffer,
        "label": LABELS[buffer],
        "seed": seed,
        "steps": steps,
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "sac": SAC_SETTINGS,
        "normalize": "VecNormalize(norm_obs=True, norm_reward=False)",
        "her": {key: value for key, value in buffer_kwargs.items() if key != "encoder"},
        "cpu_s": round(cpu_s, 1),
    }
    if buffer == "usr":
        settings["her"]["encoder"] = "RandomProjection(dim=3, decimals=2, seed=seed)"
    info_path.write_text(json.dumps(settings, indent=1) + "\n")
    print(f"{buffer} seed {seed}: success {rows[-1][1]:.2f} at step {rows[-1][0]} ({cpu_s:.0f} s CPU)", flush=True)
    return curve_path


def read_curves(out: Path, buffer: str) -> dict[int, np.ndarray]:
    """The seeds' curves of one buffer: seed -> array of (step, success_rate) rows."""
    curves = {}
    for path in sorted((out / buffer).glob("seed_*.csv")):
        with open(path, newline="") as handle:
            rows = [(int(row["step"]), float(row["success_rate"])) for row in csv.DictReader(handle)]
        curves[int(path.stem.split("_")[1])] = np.array(rows)
    return curves


def plot(out: Path, figure_path: Path, buffers=BUFFERS) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from replaycore.study.figures import save_figure

    figure, axis = plt.subplots(figsize=(6.4, 3.8))
    for buffer in buffers:
        curves = read_curves(out, buffer)
        if not curves:
            continue
        length = min(len(curve) for curve in curves.values())
        steps = next(iter(curves.values()))[:length, 0]
        rates = np.stack([curve[:length, 1] for curve in curves.values()])
        line = axis.plot(steps, rates.mean(axis=0), label=f"{LABELS[buffer]} ({len(curves)} seeds)")[0]
        axis.fill_between(steps, rates.min(axis=0), rates.max(axis=0), color=line.get_color(), alpha=0.2)
    axis.set_xlabel("environment steps")
    axis.set_ylabel("evaluation success rate")
    axis.set_ylim(-0.03, 1.03)
    axis.set_title(f"SAC + HER on {ENV_ID}: mean over seeds, range shaded")
    axis.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize="small")
    axis.grid(alpha=0.3)
    figure_path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(figure, figure_path)


def summary(out: Path, buffers=BUFFERS) -> str:
    """A markdown table of the final success rate per buffer: mean, min and max over seeds."""
    lines = ["| buffer | seeds | final success rate (mean) | min | max |", "|---|---:|---:|---:|---:|"]
    for buffer in buffers:
        finals = [curve[-1, 1] for curve in read_curves(out, buffer).values()]
        if finals:
            lines.append(
                f"| {LABELS[buffer]} | {len(finals)} | {np.mean(finals):.2f} | {min(finals):.2f} | {max(finals):.2f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--buffers", nargs="+", choices=BUFFERS, default=list(BUFFERS))
    parser.add_argument("--eval-every", type=int, default=500)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2, help="runs at once, one process each")
    parser.add_argument("--out", type=Path, default=Path("results/her-fetchreach"))
    parser.add_argument("--figure", type=Path, default=Path("docs/figures/her/fetchreach.png"))
    parser.add_argument("--plot-only", action="store_true")
    args = parser.parse_args(argv)
    if not args.plot_only:
        grid = [(buffer, seed) for seed in args.seeds for buffer in args.buffers]
        settings = (args.steps, args.eval_every, args.eval_episodes, args.out)
        if args.jobs > 1:
            with ProcessPoolExecutor(args.jobs) as pool:
                for future in [pool.submit(run, buffer, seed, *settings) for buffer, seed in grid]:
                    future.result()
        else:
            for buffer, seed in grid:
                run(buffer, seed, *settings)
    print(f"figure: {plot(args.out, args.figure, args.buffers)}")
    print(summary(args.out, args.buffers))


if __name__ == "__main__":
    main()
