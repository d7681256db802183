"""The DQN training loop: one run of (environment, buffer, seed) under a TrainConfig.

Each step acts, adds the transition, learns when due and, at a boundary, evaluates and
checkpoints. The agent is the feed-forward DQN (``agent="dqn"``: batches of transitions) or the
recurrent one (``agent="r2d2"``: sequences; the actor carries its LSTM state from step to step
and starts each episode from zeros). The run directory's files are
:mod:`replaycore.study.dqn.run_directory`'s, the checkpoint format
:mod:`replaycore.study.dqn.checkpoint`'s and the speed measurement
:mod:`replaycore.study.dqn.timing`'s.

Determinism: on CPU, with the same thread count, the same (config, env, buffer, seed) gives the
same files except speed.json, and a run resumed from a checkpoint gives the files of an
uninterrupted one. Every random source is seeded from ``seed``: torch (network init), the
epsilon-greedy RNG, the buffer, the training env and each evaluation.
"""

from __future__ import annotations

import functools
import pickle
import warnings
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch

from replaycore import make_buffer
from replaycore.batch import Batch
from replaycore.buffers.base import ReplayBuffer
from replaycore.buffers.registry import sampler_row
from replaycore.study.dqn import checkpoint
from replaycore.study.dqn.agent import UpdateResult, build_agent
from replaycore.study.dqn.recurrent_agent import PRIORITY_ETA, SequenceUpdateResult, build_recurrent_agent
from replaycore.study.dqn.config import TrainConfig, takes_priority_options
from replaycore.study.dqn.environment import EnvFactory, env_factory, storage_dtype
from replaycore.study.dqn.evaluation import evaluate
from replaycore.study.dqn.metrics import CsvLog
from replaycore.study.dqn.networks import choose_network
from replaycore.study.dqn.replay_counts import save_replay_counts
from replaycore.study.dqn.run_directory import EPISODE_COLUMNS, METRIC_COLUMNS, RunDirectory, RunResult
from replaycore.buffers.priorities import BetaSchedule
from replaycore.schedule import LinearSchedule
from replaycore.study.dqn.timing import LoopTimer

__all__ = [
    "EPISODE_COLUMNS",
    "METRIC_COLUMNS",
    "RunInputError",
    "RunResult",
    "check_inputs",
    "derived_seed",
    "resolve_device",
    "train",
]

RECENT_EPISODES = 100  # train_return_mean averages the last this many training episodes

# The loop's scalar state, saved in every checkpoint and restored from it (with the timer's).
_SAVED_COUNTERS = (
    "step",
    "updates",
    "episodes",
    "eval_count",
    "episode_return",
    "episode_length",
    "loss_sum",
    "loss_count",
    "learn_from",
    "last_eval_return",
)

# Stream tags for derived seeds (arbitrary distinct constants).
_TORCH, _ACTIONS, _BUFFER, _ENV, _EVAL = range(5)


def derived_seed(seed: int, *parts: int) -> int:
    """A 32-bit seed for one random source of the run, independent of the others."""
    return int(np.random.SeedSequence([int(seed), *map(int, parts)]).generate_state(1)[0])


def resolve_device(device: str) -> torch.device:
    """``"auto"``: CUDA when there is a device, else the CPU; anything else as
    ``replaycore.torch_output.resolve_device`` reads it (one-line errors naming ``device``)."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    from replaycore.torch_output import resolve_device as resolve

    return resolve(device)


def train(
    env: str | EnvFactory,
    buffer: str,
    config: TrainConfig,
    *,
    out_dir: str | Path,
    seed: int = 0,
    device: str = "cpu",
    progress: bool = False,
    tensorboard: bool = False,
    resume: bool = True,
    stop_at_step: int | None = None,
    env_name: str | None = None,
    extra_config: dict[str, Any] | None = None,
) -> RunResult:
    """Trains DQN with ``buffer`` (a ``make_buffer`` name) on ``env`` and writes ``out_dir``.

    ``env`` is a ``replaycore.study.envs`` name or a function ``seed -> gymnasium.Env`` (then give
    ``env_name`` for config.json). A finished run (``done.json``) is returned as it is; an
    unfinished one resumes from its checkpoint when ``resume``. ``stop_at_step`` ends the call
    early (after the checkpoint at that step, if any), as an interruption would; calling again
    continues it. A run that can make no gradient update (``total_steps`` ends before
    ``learning_starts``) warns (RuntimeWarning) before it starts.
    """
    run_dir = RunDirectory(out_dir)
    env_name, factory = _named_factory(env, env_name, config)
    if run_dir.is_done():
        return run_dir.finished_result()

    run_info = {
        "env": env_name,
        "buffer": buffer,
        "seed": int(seed),
        "config": config.to_dict(),
        **(extra_config or {}),
    }
    # The loop (env, network, optimiser) is built before config.json is written, so a run whose
    # inputs fail leaves nothing in out_dir; TensorBoard's directory comes after it too.
    loop = _built_loop(factory, buffer, config, run_dir, int(seed), device)
    try:
        run_dir.check_or_write_config(run_info)
        if tensorboard:
            loop.open_tensorboard()
        resumed = resume and run_dir.has_checkpoint()
        if resumed:
            loop.restore()
        else:
            loop.start_fresh()
        run_dir.record_provenance(loop.step, fresh=not resumed)
        loop.warn_if_no_updates()
        return loop.run(progress=progress, stop_at_step=stop_at_step, label=env_name)
    finally:
        loop.close()


class RunInputError(ValueError):
    """An input of a run that its environment, network, optimiser or buffer refuses (a buffer
    option it does not take, say); raised before the run writes anything."""


def check_inputs(
    env: str | EnvFactory, buffer: str, config: TrainConfig, out_dir: str | Path, *, seed: int = 0, device: str = "cpu"
) -> None:
    """Builds what :func:`train` builds from its inputs before it writes anything (the
    environment, network, optimiser and buffer) and discards it, writing nothing:
    :class:`RunInputError` names the first input refused. ``replaycore train`` calls it before
    ``--fresh`` deletes a run's files."""
    _, factory = _named_factory(env, None, config)
    _built_loop(factory, buffer, config, RunDirectory(out_dir), int(seed), device).close()


def _named_factory(env: str | EnvFactory, env_name: str | None, config: TrainConfig) -> tuple[str, EnvFactory]:
    if isinstance(env, str):
        try:
            return env, env_factory(env, config)
        except (ValueError, TypeError) as error:
            raise RunInputError(str(error)) from error
    if callable(env):
        return env_name or getattr(env, "__name__", "custom"), env
    raise TypeError(f"env: expected an environment name or a function seed -> env, got {type(env).__name__}")


def _built_loop(
    factory: EnvFactory, buffer: str, config: TrainConfig, run_dir: RunDirectory, seed: int, device: str
) -> _TrainingLoop:
    try:
        return _TrainingLoop(factory, buffer, config, run_dir, seed, resolve_device(device))
    except (ValueError, TypeError) as error:
        raise RunInputError(str(error)) from error


class _TrainingLoop:
    """The mutable state of one run; ``restore`` and ``_checkpoint`` are exact inverses."""

    def __init__(
        self,
        factory: EnvFactory,
        buffer_name: str,
        config: TrainConfig,
        run_dir: RunDirectory,
        seed: int,
        device: torch.device,
    ) -> None:
        self.factory, self.buffer_name, self.config, self.run_dir, self.seed = (
            factory,
            buffer_name,
            config,
            run_dir,
            seed,
        )
        self.out = run_dir.path
        self.env = factory(derived_seed(seed, _ENV))
        space = self.env.observation_space
        self.obs_shape = tuple(int(d) for d in space.shape)
        self.obs_dtype = storage_dtype(space)
        torch.manual_seed(derived_seed(seed, _TORCH))
        self.recurrent = config.agent == "r2d2"
        refusal = sampler_row(buffer_name).cls.sequences_refusal() if self.recurrent else None
        if refusal:
            raise ValueError(
                f"buffer: the r2d2 agent replays sequences, and '{buffer_name}' samples none ({refusal}); give another buffer"
            )
        # The r2d2 actor's LSTM state before the current observation (None for dqn).
        self.recurrent_state: np.ndarray | None = None
        self.agent: Any
        if self.recurrent:
            recurrent_agent = build_recurrent_agent(self.env, config, device)
            self.recurrent_state = recurrent_agent.initial_state()
            self.agent = recurrent_agent
        else:
            self.agent = build_agent(self.env, config, device)
        self.stores_state = self.recurrent and config.recurrent_state == "stored"
        self.network_kind = choose_network(self.obs_shape) if config.network == "auto" else config.network
        self.rng = np.random.default_rng(derived_seed(seed, _ACTIONS))
        self.epsilon = LinearSchedule(config.eps_start, config.eps_end, config.eps_decay_steps)
        self.beta = BetaSchedule(config.beta_start, config.beta_end, config.total_steps)
        # Built here, before anything is written, so that an option the buffer refuses fails
        # first; restore replaces it with the checkpoint's.
        self.buffer: ReplayBuffer = self._new_buffer(derived_seed(seed, _BUFFER))
        self.writer: Any = None  # a TensorBoard SummaryWriter, once open_tensorboard is called
        self.timer = LoopTimer()
        # Counters (all saved in checkpoints).
        self.step = 0
        self.updates = 0
        self.episodes = 0
        self.eval_count = 0
        self.episode_return = 0.0
        self.episode_length = 0
        self.loss_sum = 0.0
        self.loss_count = 0
        self.recent_returns: deque[float] = deque(maxlen=RECENT_EPISODES)
        self.learn_from = config.learning_starts
        self.obs: np.ndarray  # set by start_fresh or restore
        self.last_eval_return: float | None = None
        self.logs: list[CsvLog] = []  # opened by start_fresh or restore: metrics.csv, episodes.csv

    # -- setup ----------------------------------------------------------------------------
    def open_tensorboard(self) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(self.run_dir.tensorboard_dir))

    def _new_buffer(self, seed: int) -> ReplayBuffer:
        options = dict(self.config.buffer_options.get(self.buffer_name, {}))
        if takes_priority_options(self.buffer_name):
            options.setdefault("weight_normalization", self.config.weight_normalization)
        if self.stores_state:  # the actor's state before each step, stored with the step
            options["extra_spec"] = {"recurrent_state": (self.agent.state_shape, np.float32)}
        return make_buffer(
            self.buffer_name,
            capacity=self.config.capacity,
            obs_shape=self.obs_shape,
            obs_dtype=self.obs_dtype,
            seed=seed,
            n_step=self.config.n_step,
            gamma=self.config.gamma,
            **options,
        )

    def _open_logs(self, *, resume_at_step: int | None) -> None:
        self.metrics, self.episode_log = self.run_dir.open_logs(resume_at_step=resume_at_step)
        self.logs = [self.metrics, self.episode_log]

    def start_fresh(self) -> None:
        obs, _ = self.env.reset()  # the factory seeded the env: its first reset uses that seed
        self.obs = np.asarray(obs, dtype=self.obs_dtype)
        self._open_logs(resume_at_step=None)

    def restore(self) -> None:
        state = checkpoint.load_state(self.out)
        self.agent.load_state_dict(state["agent"])
        self.rng.bit_generator.state = state["numpy_rng"]
        torch.set_rng_state(state["torch_rng"])
        for name in _SAVED_COUNTERS:
            setattr(self, name, state[name])
        self.timer.load_state(state)
        self.recent_returns = deque(state["recent_returns"], maxlen=RECENT_EPISODES)
        self.env.close()
        if state["env"] is not None:
            self.env = pickle.loads(state["env"])
            self.obs = state["obs"]
            # A checkpoint written before the r2d2 agent existed has no recurrent state (a dqn run's is None).
            self.recurrent_state = state.get("recurrent_state")
        else:
            self.env = self.factory(derived_seed(self.seed, _ENV, self.step))
            obs, _ = self.env.reset()
            self.obs, self.episode_return, self.episode_length = np.asarray(obs, dtype=self.obs_dtype), 0.0, 0
            self.recurrent_state = self.agent.initial_state() if self.recurrent else None
        buffer_path = checkpoint.checkpoint_dir(self.out) / checkpoint.BUFFER_FILE
        if state["buffer_total_added"] is not None:
            buffer = ReplayBuffer.load(buffer_path)  # data, indices, counters and RNG state: exact
            if buffer.total_added != state["buffer_total_added"] or buffer.name != self.buffer_name:
                raise ValueError(
                    f"{buffer_path}: expected the {self.buffer_name} buffer of step {self.step} "
                    f"({state['buffer_total_added']} transitions added), got {buffer.name} with "
                    f"{buffer.total_added}"
                )
            self.buffer = buffer
        else:
            # The buffer restarts empty: learning waits until it holds learning_starts again.
            warnings.warn(
                f"resuming {self.out} at step {self.step} with an empty buffer (checkpoint_buffer=False); "
                f"learning resumes at step {self.step + self.config.learning_starts}",
                RuntimeWarning,
                stacklevel=2,
            )
            self.buffer = self._new_buffer(derived_seed(self.seed, _BUFFER, self.step))
            self.learn_from = self.step + self.config.learning_starts
        self._open_logs(resume_at_step=self.step)

    def close(self) -> None:
        for log in self.logs:
            log.close()
        if self.writer is not None:
            self.writer.close()
        self.env.close()

    def warn_if_no_updates(self) -> None:
        """Warns when no step left in the run reaches ``learn_from`` on a ``train_every`` multiple."""
        config = self.config
        first = max(self.learn_from, self.step + 1)
        first_update = -(-first // config.train_every) * config.train_every
        if self.updates == 0 and first_update > config.total_steps:
            warnings.warn(
                f"{self.out}: total_steps={config.total_steps} ends before learning starts at step "
                f"{self.learn_from} (learning_starts={config.learning_starts}), so this run makes no "
                f"gradient update; raise total_steps (--steps) or lower learning_starts "
                f"(--set learning_starts=N)",
                RuntimeWarning,
                stacklevel=3,
            )

    # -- the loop -------------------------------------------------------------------------
    def run(self, *, progress: bool, stop_at_step: int | None, label: str | None = None) -> RunResult:
        from tqdm.auto import tqdm

        config = self.config
        end = config.total_steps if stop_at_step is None else min(stop_at_step, config.total_steps)
        bar = tqdm(
            total=config.total_steps,
            initial=self.step,
            disable=not progress,
            unit="step",
            desc=f"{label + ' ' if label else ''}{self.buffer_name} seed {self.seed}",
            mininterval=1.0,
        )
        self.timer.start(self.step)
        while self.step < end:
            self._act_and_store()
            if self._learning_due():
                self._learn()
            if self.step % config.target_every == 0:
                self.agent.sync_target()
            bar.update(1)
            if self._at_boundary():
                self._boundary()
        bar.close()
        self.timer.take_cpu()
        if self.step < config.total_steps:  # stopped early: time since the last boundary is dropped
            return RunResult(
                self.out,
                self.step,
                False,
                self.last_eval_return,
                self.timer.steps_per_second,
                self.timer.buffer_share,
                self.updates,
            )
        return self._finish()

    def _act_and_store(self) -> None:
        config = self.config
        state_after = None
        if self.recurrent:
            action, state_after = self.agent.act(self.obs, self.recurrent_state, self.epsilon(self.step), self.rng)
        else:
            action = self.agent.act(self.obs, self.epsilon(self.step), self.rng)
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        next_obs = np.asarray(next_obs, dtype=self.obs_dtype)
        # With timeout_is_terminal a time limit is stored as terminal (the TER code's protocol).
        stored_terminal = bool(terminated) or (config.timeout_is_terminal and bool(truncated))
        add = self.buffer.add
        if self.stores_state and self.recurrent_state is not None:
            add = functools.partial(add, extra={"recurrent_state": self.recurrent_state})
        self.timer.buffer_call(
            add,
            self.obs,
            action,
            float(reward) * config.reward_scale,
            next_obs,
            stored_terminal,
            bool(truncated),
        )
        self.episode_return += float(reward)
        self.episode_length += 1
        self.step += 1
        if terminated or truncated:
            self._end_episode()
        else:
            self.obs = next_obs
            self.recurrent_state = state_after

    def _learning_due(self) -> bool:
        config = self.config
        return (
            self.step >= self.learn_from
            and self.step % config.train_every == 0
            and len(self.buffer) >= config.batch_size
        )

    def _learn(self) -> None:
        if self.recurrent:
            self._learn_from_sequences()
            return
        batch: Batch = self.timer.buffer_call(self._sample)
        result: UpdateResult = self.agent.update(batch)
        self.timer.buffer_call(self.buffer.update_priorities, batch.index, self._priority_errors(result.td_error))
        self._count_update(result.loss)

    def _learn_from_sequences(self) -> None:
        """One r2d2 update: sequences, from their stored (or zero) initial state; each sequence
        with a trained step gets R2D2's sequence priority over those steps."""
        sequences = self.timer.buffer_call(self._sample_sequences)
        initial_state = sequences.extra["recurrent_state"][:, 0] if self.stores_state else None
        result: SequenceUpdateResult = self.agent.update(sequences, initial_state)
        rows = result.mask.any(axis=1)  # a sequence whose episode ends within its burn-in trains nothing
        update = functools.partial(self.buffer.update_sequence_priorities, eta=PRIORITY_ETA)
        td_error = self._priority_errors(result.td_error)
        self.timer.buffer_call(update, sequences.start[rows], td_error[rows], result.mask[rows])
        self._count_update(result.loss)

    def _priority_errors(self, td_error: np.ndarray) -> np.ndarray:
        """The TD errors in ``priority_error_units``, clipped at ``priority_error_max``."""
        if self.config.priority_error_units == "env":
            td_error = td_error / self.config.reward_scale
        if self.config.priority_error_max is not None:
            td_error = np.clip(td_error, -self.config.priority_error_max, self.config.priority_error_max)
        return td_error

    def _count_update(self, loss: float) -> None:
        self.updates += 1
        self.loss_sum += loss
        self.loss_count += 1

    def _sample(self) -> Batch:
        self.beta.apply(self.buffer, self.step)  # PER, PSR and TER mixed with PER anneal their weights' exponent
        batch: Batch = self.buffer.sample(self.config.batch_size)
        return batch

    def _sample_sequences(self) -> Any:
        self.beta.apply(self.buffer, self.step)
        config = self.config
        return self.buffer.sample_sequences(config.batch_size, config.sequence_length, config.burn_in)

    def _evaluation_due(self) -> bool:
        return self.step % self.config.eval_every == 0 or self.step == self.config.total_steps

    def _checkpoint_due(self) -> bool:
        every = self.config.checkpoint_every
        return every is not None and self.step % every == 0 and self.step < self.config.total_steps

    def _at_boundary(self) -> bool:
        every = self.config.checkpoint_every
        return self._evaluation_due() or (every is not None and self.step % every == 0)

    def _boundary(self) -> None:
        """Evaluates and checkpoints as due; their time is kept out of the speed measurement."""
        self.timer.end_segment(self.step)
        if self._evaluation_due():
            self._evaluate()
        if self._checkpoint_due():
            self.timer.take_cpu()  # saved with the checkpoint
            self._checkpoint()
        self.timer.start_segment(self.step)

    def _end_episode(self) -> None:
        self.episodes += 1
        self.recent_returns.append(self.episode_return)
        self.episode_log.write(
            {"step": self.step, "episode": self.episodes, "return": self.episode_return, "length": self.episode_length}
        )
        if self.writer is not None:
            self.writer.add_scalar("train/episode_return", self.episode_return, self.step)
        obs, _ = self.env.reset()
        self.obs = np.asarray(obs, dtype=self.obs_dtype)
        self.episode_return, self.episode_length = 0.0, 0
        if self.recurrent:
            self.recurrent_state = self.agent.initial_state()

    def _evaluate(self) -> None:
        config = self.config
        self.eval_count += 1
        eval_seed = derived_seed(self.seed, _EVAL, self.eval_count)
        # A fresh env per evaluation, so none carries state from the last. With a fixed layout
        # the env seed *is* the layout: evaluate on the training layout.
        eval_env = self.factory(derived_seed(self.seed, _ENV) if config.fixed_layout else eval_seed)
        try:
            result = evaluate(
                self.agent,
                eval_env,
                episodes=config.eval_episodes,
                epsilon=config.eval_epsilon,
                seed=eval_seed,
                obs_dtype=self.obs_dtype,
            )
        finally:
            eval_env.close()
        returns = result.returns
        self.last_eval_return = float(returns.mean())
        row = {
            "step": self.step,
            "eval_return": self.last_eval_return,
            "eval_return_min": float(returns.min()),
            "eval_return_max": float(returns.max()),
            "eval_return_std": float(returns.std()),
            "eval_length_mean": float(result.lengths.mean()),
            "epsilon": float(self.epsilon(self.step)),
            "episodes": self.episodes,
            "train_return_mean": float(np.mean(self.recent_returns)) if self.recent_returns else "",
            "loss_mean": self.loss_sum / self.loss_count if self.loss_count else "",
            "updates": self.updates,
        }
        self.metrics.write(row)
        if self.writer is not None:
            self.writer.add_scalar("eval/return", self.last_eval_return, self.step)
            if self.loss_count:
                self.writer.add_scalar("train/loss", row["loss_mean"], self.step)
        self.loss_sum, self.loss_count = 0.0, 0

    def _checkpoint(self) -> None:
        """Saves everything ``restore`` needs, and the replay counters of this moment. With
        ``checkpoint_buffer`` the buffer is saved whole (its own checkpoint format: contents,
        indices, counters, RNG state), so a resumed run equals an uninterrupted one. The buffer
        file is written first and state.pt last: a crash in between leaves the previous
        state.pt, whose ``buffer_total_added`` then no longer matches, and restore refuses."""
        save_replay_counts(self.run_dir.replay_counts_path(self.step), self.buffer, self.step)
        buffer_total_added = None
        if self.config.checkpoint_buffer:
            directory = checkpoint.checkpoint_dir(self.out)
            directory.mkdir(parents=True, exist_ok=True)
            self.buffer.save(directory / checkpoint.BUFFER_FILE)
            buffer_total_added = self.buffer.total_added
        state = {
            "agent": self.agent.state_dict(),
            "numpy_rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "env": checkpoint.pickle_env(self.env),
            "obs": self.obs,
            "recurrent_state": self.recurrent_state,
            "recent_returns": list(self.recent_returns),
            "buffer_total_added": buffer_total_added,
        }
        for name in _SAVED_COUNTERS:
            state[name] = getattr(self, name)
        state.update(self.timer.state())
        checkpoint.save_state(self.out, state)

    def _finish(self) -> RunResult:
        save_replay_counts(self.run_dir.replay_counts_path(None), self.buffer, self.step)
        timer = self.timer
        speed: dict[str, Any] = {
            "steps_per_second": timer.steps_per_second,
            "buffer_share": timer.buffer_share,
            "loop_seconds": timer.loop_seconds,
            "buffer_seconds": timer.buffer_seconds,
            "timed_steps": timer.timed_steps,
            "cpu_seconds": timer.cpu_seconds,
            "steps_per_cpu_second": self.step / timer.cpu_seconds if timer.cpu_seconds > 0 else 0.0,
            "updates": self.updates,
            "network": self.network_kind,
            "device": str(self.agent.device),
            "torch_threads": torch.get_num_threads(),
        }
        done = {
            "steps": self.step,
            "final_eval_return": self.last_eval_return,
            "steps_per_second": speed["steps_per_second"],
            "buffer_share": speed["buffer_share"],
            "updates": self.updates,
        }
        self.run_dir.write_finished(self.agent.online.state_dict(), speed, done)
        return RunResult(
            self.out,
            self.step,
            True,
            self.last_eval_return,
            speed["steps_per_second"],
            speed["buffer_share"],
            self.updates,
        )
