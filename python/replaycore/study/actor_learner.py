"""An Ape-X-style actor–learner DQN on the replay server (Horgan et al., 2018).

K actor processes each play their own copy of the environment with a fixed epsilon from
Ape-X's ladder, ``epsilon_i = base ** (1 + exponent * i / (K - 1))`` (base 0.4, exponent 7;
one actor gets ``base``), pull the learner's newest weights every ``pull_every`` of their steps
and write through a :class:`~replaycore.server.Writer`. The learner (this process) samples the
server with prefetch, makes the double-DQN update of :class:`replaycore.study.dqn.agent.DQNAgent` and
sends the TD errors back as priorities. A ``SampleToInsertRatio`` limiter with
``samples_per_insert = batch_size / train_every`` and ``min_size_to_sample = learning_starts``
keeps the replay ratio of the single-process trainer, so the two make about the same number of
updates per environment step, and a run of ``total_steps`` environment steps is comparable
with ``replaycore.study.dqn.train``'s.

With ``actor_priorities`` the actors send each transition's initial priority, its one-step TD
error under the actor's copy of the network (Ape-X), instead of the buffer's largest priority.

The run writes ``metrics.csv`` (``step`` = environment steps inserted so far, the evaluation
return, updates and wall-clock seconds), ``episodes.csv`` (each actor's training episodes) and
``summary.json`` into ``out_dir``. It does not resume: checkpointing is the server's
(``server_checkpoint_dir``), for the server's own faults.

An actor whose process dies (killed, out of memory) is not restarted: the learner warns once
(:class:`ActorDied`, naming the actor and how many of its steps it played), goes on with the
others, and writes every file as usual; the run ends short of ``total_steps``, and
``summary.json`` lists the lost actors under ``lost_actors``. ``episodes.csv`` keeps a lost
actor's episodes up to its last weight pull.
"""

from __future__ import annotations

import csv
import json
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from replaycore import _validation as check
from replaycore.server.errors import RateLimiterTimeout
from replaycore.server.rate_limiter import SampleToInsertRatio
from replaycore.server.server import ReplayServer

import ray

__all__ = ["ActorDied", "epsilon_ladder", "run_train_actors", "train_actor_learner"]

# Stream tags of derived seeds: those of replaycore.study.dqn.trainer (torch, buffer, env, eval) and the actors'.
_TORCH, _ACTIONS, _BUFFER, _ENV, _EVAL, _ACTOR = range(6)
_CHUNK = 64  # transitions per writer chunk
_PRIORITY_BLOCK = 32  # with actor_priorities, TD errors are computed for this many steps at once
# Seconds a learner's sample waits for the rate limiter before the learner checks whether every
# actor has finished: a run ends at most this long after its last insert.
_LEARNER_WAIT = 0.25


def epsilon_ladder(actors: int, base: float = 0.4, exponent: float = 7.0) -> list[float]:
    """Ape-X's per-actor exploration rates: ``base ** (1 + exponent * i / (actors - 1))``."""
    actors = check.positive_int("actors", actors)
    if actors == 1:
        return [base]
    return [base ** (1 + exponent * i / (actors - 1)) for i in range(actors)]


class ActorDied(RuntimeWarning):
    """An actor's process died during :func:`train_actor_learner`; the run went on without it."""


class WeightStore:
    """Holds the ObjectRef of the learner's newest weights, and what each actor reported of its
    progress: its steps played and its finished episodes (a Ray actor, outliving the actors)."""

    def __init__(self) -> None:
        self.ref = None
        self.version = 0
        self.steps: dict[int, int] = {}
        self.episodes: list[tuple[int, int, float, int]] = []

    def publish(self, boxed: list) -> None:  # a list, so that Ray passes the ObjectRef itself
        self.ref = boxed[0]
        self.version += 1

    def sync(self, index: int, steps: int, episodes: list) -> tuple[int, Any]:
        """Records actor ``index``'s progress; returns the newest weights."""
        self.steps[index] = steps
        self.episodes.extend(episodes)
        return self.version, [self.ref]

    def progress(self) -> tuple[dict[int, int], list[tuple[int, int, float, int]]]:
        return self.steps, sorted(self.episodes)


class ActorProcess:
    """One actor: its env, its epsilon, a copy of the network and a writer (a Ray actor)."""

    def __init__(
        self,
        env_name: str,
        config: Any,
        server: ReplayServer,
        store: Any,
        index: int,
        epsilon: float,
        seed: int,
        pull_every: int,
        actor_priorities: bool,
    ) -> None:
        import torch

        from replaycore.study.dqn.agent import build_agent
        from replaycore.study.dqn.environment import env_factory, storage_dtype
        from replaycore.study.dqn.trainer import derived_seed

        torch.set_num_threads(1)
        self.config = config
        self.env = env_factory(env_name, config)(derived_seed(seed, _ENV, _ACTOR, index))
        self.obs_dtype = storage_dtype(self.env.observation_space)
        self.agent = build_agent(self.env, config, "cpu")
        self.rng = np.random.default_rng(derived_seed(seed, _ACTIONS, _ACTOR, index))
        self.writer = server.writer(chunk_size=_CHUNK)
        self.store, self.index, self.epsilon = store, index, epsilon
        self.pull_every, self.actor_priorities = pull_every, actor_priorities
        self.version = 0
        obs, _ = self.env.reset()
        self.obs = np.asarray(obs, dtype=self.obs_dtype)

    def _pull(self, steps: int, episodes: list) -> None:
        version, boxed = ray.get(self.store.sync.remote(self.index, steps, episodes))
        if version > self.version and boxed[0] is not None:
            self.agent.online.load_state_dict(ray.get(boxed[0]))
            self.agent.sync_target()
            self.version = version

    def _write(self, rows: list[tuple]) -> None:
        obs, action, reward, next_obs, terminated, truncated = (np.asarray(c) for c in zip(*rows))
        priority = None
        if self.actor_priorities:
            import torch

            from replaycore.batch import Batch

            n = len(rows)
            batch = Batch(
                obs, action.astype(np.int64), reward.astype(np.float32), next_obs, terminated,
                np.ones(n, np.float32), np.zeros(n, np.int64), None,
            )  # fmt: skip
            with torch.no_grad():
                _, td_error = self.agent.loss(batch)
            priority = td_error.to(torch.float64).cpu().numpy()
            if self.config.priority_error_units == "env":
                priority = priority / self.config.reward_scale
            if self.config.priority_error_max is not None:
                priority = np.clip(priority, -self.config.priority_error_max, self.config.priority_error_max)
        self.writer.add_batch(obs, action, reward, next_obs, terminated, truncated, priority=priority)

    def run(self, steps: int) -> None:
        """Plays ``steps`` steps, reporting its episodes, as (actor, actor step, return, length),
        to the store at each weight pull and at the end."""
        config = self.config
        episodes: list[tuple[int, int, float, int]] = []
        episode_return, episode_length = 0.0, 0
        rows: list[tuple] = []
        for step in range(steps):
            if step % self.pull_every == 0:
                self._pull(step, episodes)
                episodes = []
            action = self.agent.act(self.obs, self.epsilon, self.rng)
            next_obs, reward, terminated, truncated, _ = self.env.step(action)
            next_obs = np.asarray(next_obs, dtype=self.obs_dtype)
            stored_terminal = bool(terminated) or (config.timeout_is_terminal and bool(truncated))
            rows.append(
                (self.obs, action, float(reward) * config.reward_scale, next_obs, stored_terminal, bool(truncated))
            )
            episode_return += float(reward)
            episode_length += 1
            if terminated or truncated:
                episodes.append((self.index, step + 1, episode_return, episode_length))
                episode_return, episode_length = 0.0, 0
                obs, _ = self.env.reset()
                self.obs = np.asarray(obs, dtype=self.obs_dtype)
            else:
                self.obs = next_obs
            if len(rows) == _PRIORITY_BLOCK:
                self._write(rows)
                rows = []
        if rows:
            self._write(rows)
        self.writer.close()
        ray.get(self.store.sync.remote(self.index, steps, episodes))


def train_actor_learner(
    env: str,
    buffer: str,
    config: Any,
    *,
    out_dir: str | Path,
    actors: int = 2,
    seed: int = 0,
    device: str = "cpu",
    pull_every: int = 400,
    publish_every: int = 100,
    actor_priorities: bool = False,
    prefetch: int = 2,
    server_checkpoint_dir: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Trains DQN with ``actors`` actor processes and one learner (module docstring) on a
    ``replaycore.study.envs`` environment ``env`` with the ``make_buffer`` sampler ``buffer``; returns
    the summary written to ``out_dir/summary.json``.

    ``config`` is a :class:`replaycore.study.dqn.config.TrainConfig`: ``total_steps`` environment
    steps in all (split evenly over the actors), the learner's settings, ``eval_every``.
    Starts a local Ray instance unless one is running (``ray.init(address=...)`` first to use a
    cluster)."""
    import torch

    from replaycore.buffers.registry import BUFFERS
    from replaycore.study.dqn.agent import build_agent
    from replaycore.study.dqn.config import TrainConfig, takes_priority_options
    from replaycore.study.dqn.environment import env_factory, storage_dtype
    from replaycore.study.dqn.evaluation import evaluate
    from replaycore.study.dqn.schedule import LinearSchedule
    from replaycore.study.dqn.trainer import derived_seed, resolve_device

    if not isinstance(config, TrainConfig):
        raise TypeError(f"config: expected a replaycore.study.dqn.config.TrainConfig, got {type(config).__name__}")
    if not isinstance(buffer, str) or buffer.lower() not in BUFFERS:
        raise ValueError(f"buffer: expected one of {', '.join(BUFFERS)}, got {buffer!r}")
    buffer = buffer.lower()
    actors = check.positive_int("actors", actors)
    pull_every = check.positive_int("pull_every", pull_every)
    publish_every = check.positive_int("publish_every", publish_every)
    seed = check.integer("seed", seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if not ray.is_initialized():
        ray.init(num_cpus=actors + 1, include_dashboard=False, log_to_driver=False)

    factory = env_factory(env, config)
    probe = factory(derived_seed(seed, _ENV))
    obs_dtype = storage_dtype(probe.observation_space)
    obs_shape = tuple(int(d) for d in probe.observation_space.shape)
    torch.manual_seed(derived_seed(seed, _TORCH))
    learner_device = resolve_device(device)
    agent = build_agent(probe, config, learner_device)
    probe.close()

    options = dict(config.buffer_options.get(buffer, {}))
    if takes_priority_options(buffer):
        options.setdefault("weight_normalization", config.weight_normalization)
    spi = config.batch_size / config.train_every
    min_size = max(config.learning_starts, config.batch_size)
    error_buffer = max(4.0 * _CHUNK * spi, 4.0 * config.batch_size, 2 * max(1.0, spi))
    limiter = SampleToInsertRatio(samples_per_insert=spi, min_size_to_sample=min_size, error_buffer=error_buffer)
    server = ReplayServer(
        buffer,
        capacity=config.capacity,
        obs_shape=obs_shape,
        obs_dtype=obs_dtype,
        seed=derived_seed(seed, _BUFFER),
        n_step=config.n_step,
        gamma=config.gamma,
        rate_limiter=limiter,
        checkpoint_dir=server_checkpoint_dir,
        num_cpus=0,
        **options,
    )
    store: Any = ray.remote(WeightStore).options(num_cpus=0).remote()

    def publish() -> None:
        state = {k: v.detach().cpu() for k, v in agent.online.state_dict().items()}
        ray.get(store.publish.remote([ray.put(state)]))

    publish()
    ladder = epsilon_ladder(actors)
    remote_actor: Any = ray.remote(ActorProcess).options(num_cpus=1)
    steps_per_actor = [
        config.total_steps // actors + (1 if i < config.total_steps % actors else 0) for i in range(actors)
    ]
    handles = [
        remote_actor.remote(env, config, server, store, i, ladder[i], seed, pull_every, actor_priorities)
        for i in range(actors)
    ]
    running = {handle.run.remote(steps): i for i, (handle, steps) in enumerate(zip(handles, steps_per_actor))}
    lost: list[int] = []

    def settle(timeout: float | None) -> bool:
        """Takes the actors' runs that ended (all of them with ``timeout=None``), warning once
        for each actor that died; True when none is left running."""
        if not running:
            return True
        done, _ = ray.wait(list(running), num_returns=len(running), timeout=timeout)
        for ref in done:
            index = running.pop(ref)
            try:
                ray.get(ref)
            except ray.exceptions.RayActorError:
                lost.append(index)
                played = ray.get(store.progress.remote())[0].get(index, 0)
                warnings.warn(
                    f"actor {index} died after about {played:,} of its {steps_per_actor[index]:,} steps; "
                    f"the run goes on with the {len(running)} other actor(s) and ends short of "
                    f"total_steps ({config.total_steps:,}); summary.json lists it under lost_actors",
                    ActorDied,
                    stacklevel=3,
                )
        return not running

    sampler = server.sampler(config.batch_size, prefetch=prefetch, device=learner_device, timeout=_LEARNER_WAIT)
    beta = LinearSchedule(config.beta_start, config.beta_end, config.total_steps)
    target_updates = max(1, config.target_every // config.train_every)
    metrics_file = (out / "metrics.csv").open("w", newline="")
    metrics = csv.writer(metrics_file)
    metrics.writerow(["step", "eval_return", "eval_return_min", "eval_return_max", "updates", "loss_mean", "wall_s"])
    start = time.monotonic()
    updates, eval_count, loss_sum, loss_count = 0, 0, 0.0, 0
    next_eval = config.eval_every
    inserts = 0

    def run_evaluation(step: int) -> float:
        nonlocal eval_count, loss_sum, loss_count
        eval_count += 1
        eval_seed = derived_seed(seed, _EVAL, eval_count)
        eval_env = factory(eval_seed)
        try:
            result = evaluate(
                agent, eval_env, episodes=config.eval_episodes, epsilon=config.eval_epsilon, seed=eval_seed,
                obs_dtype=obs_dtype,
            )  # fmt: skip
        finally:
            eval_env.close()
        mean = float(result.returns.mean())
        metrics.writerow([
            step, mean, float(result.returns.min()), float(result.returns.max()), updates,
            loss_sum / loss_count if loss_count else "", round(time.monotonic() - start, 2),
        ])  # fmt: skip
        metrics_file.flush()
        loss_sum, loss_count = 0.0, 0
        if progress:
            print(
                f"step {step}: eval return {mean:.2f}, {updates} updates, {time.monotonic() - start:.0f} s", flush=True
            )
        return mean

    last_eval = None
    try:
        finished = False
        while not finished:
            if updates % 50 == 0:
                settle(timeout=0)
                inserts = server.stats()["inserts"]
                if server.priorities is not None:
                    server.priorities.beta = beta(inserts)
                while inserts >= next_eval:
                    last_eval = run_evaluation(next_eval)
                    next_eval += config.eval_every
            try:
                batch = sampler.sample()
            except RateLimiterTimeout:
                finished = settle(timeout=0)
                continue
            result = agent.update(batch)
            td_error = result.td_error
            if config.priority_error_units == "env":
                td_error = td_error / config.reward_scale
            if config.priority_error_max is not None:
                td_error = np.clip(td_error, -config.priority_error_max, config.priority_error_max)
            sampler.update_priorities(batch.index, td_error)
            updates += 1
            loss_sum += result.loss
            loss_count += 1
            if updates % target_updates == 0:
                agent.sync_target()
            if updates % publish_every == 0:
                publish()
        settle(timeout=None)
        episodes = ray.get(store.progress.remote())[1]
        sampler.close()
        stats = server.stats()
        inserts = stats["inserts"]
        if next_eval - config.eval_every < inserts:
            last_eval = run_evaluation(inserts)
    finally:
        metrics_file.close()
    wall = time.monotonic() - start
    with (out / "episodes.csv").open("w", newline="") as episode_file:
        episode_log = csv.writer(episode_file)
        episode_log.writerow(["actor", "actor_step", "return", "length"])
        episode_log.writerows(episodes)
    summary = {
        "env": env,
        "buffer": buffer,
        "seed": seed,
        "actors": actors,
        "epsilons": ladder,
        "actor_priorities": actor_priorities,
        "steps": inserts,
        "lost_actors": sorted(lost),
        "updates": updates,
        "final_eval_return": last_eval,
        "wall_s": round(wall, 2),
        "steps_per_second": round(inserts / wall, 1) if wall > 0 else None,
        "samples_per_insert": stats["samples_per_insert"],
        "insert_waits": stats["insert_waits"],
        "sample_waits": stats["sample_waits"],
        "config": config.to_dict(),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    server.close()
    for handle in handles:
        ray.kill(handle)
    ray.kill(store)
    return summary


def run_train_actors(args: Any, config: Any) -> int:
    """``replaycore train --actors K``: the command line's checked arguments and config."""
    summary = train_actor_learner(
        args.env,
        args.buffer,
        config,
        out_dir=args.out,
        actors=args.actors,
        seed=args.seed,
        device=args.device,
        progress=not args.no_progress,
    )
    keys = ("steps", "updates", "final_eval_return", "wall_s", "steps_per_second", "samples_per_insert")
    print(json.dumps({"out_dir": str(args.out), **{k: summary[k] for k in keys}}))
    return 0
