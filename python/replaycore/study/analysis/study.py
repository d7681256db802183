"""The offline study: one data set, replayed by every sampler into a tabular Q-learner.

For each environment:

1. collect ``transitions`` steps of a uniformly random behaviour policy;
2. for each sampler, fill a fresh buffer (capacity = the data, so nothing is evicted) with
   the whole data set, draw ``batches`` batches of ``batch_size`` and feed each to a
   :class:`~replaycore.study.analysis.qlearning.TabularQLearner` keyed by the buffer's state keys;
   PER, PSR (and TER's mixed part) get the learner's TD errors as priorities (beta annealed
   linearly from 0.4 to 1 over the batches). By default every sampler updates with the same
   step size, so differences in propagation come only from *which* transitions are replayed;
   ``importance_weights=True`` scales PER's updates by its importance weights instead (with
   exact tabular TD errors some priorities fall to ``eps``, and the weights normalised by
   their maximum then shrink every other update by orders of magnitude);
3. record the buffer's replay counters (transition, state, state-action) and, at evenly
   spaced points, how far the values have propagated: the greedy goal rate (fraction of the
   solvable episode starts from which the learner's greedy policy reaches the goal in the
   data's own transitions) and the relative value error ``mean_s |V(s) - V*(s)| / mean_s |V*(s)|``
   against the empirical MDP's optimal values (:mod:`~replaycore.study.analysis.empirical_mdp`).

All samplers see the same data and share one encoder, so their keys agree.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

import replaycore as rc
from replaycore.study.analysis.distributions import KINDS, DistributionStats, describe
from replaycore.study.analysis.empirical_mdp import EmpiricalMDP
from replaycore.study.analysis.experience import Experience, collect_random_experience
from replaycore.study.analysis.qlearning import TabularQLearner
from replaycore._validation import positive_int
from replaycore.buffers.options import DEFAULTS
from replaycore.buffers.priorities import BetaSchedule
from replaycore.study.observation_modes import check_observation

# The study's samplers (not the library's table, replaycore.SAMPLERS): sampler name -> (buffer
# name, options). Every buffer of the library's
# table with its defaults, under its short name ("ter": half of each batch from PER, one
# predecessor per expanded node, as in the TER code's PER-mixed config maxp_1_rs.gin), and one
# variant after its buffer: "ter-search", TER's search alone (mix_ratio 0) with 3 predecessors
# per expanded node, as in the TER code's pure-TER config (rs.gin).
VARIANTS: dict[str, tuple[str, dict]] = {"ter-search": ("ter", {"mix_ratio": 0.0, "max_predecessors": 3})}
STUDY_SAMPLERS: dict[str, tuple[str, dict]] = {}
for _row in rc.SAMPLERS:
    STUDY_SAMPLERS[_row.name] = (_row.name, {})
    STUDY_SAMPLERS.update({name: variant for name, variant in VARIANTS.items() if variant[0] == _row.name})
# Earlier names, still accepted: "ter-mix" was the library's TER.
ALIASES: dict[str, str] = {"ter-mix": "ter"}


def sampler_name(name: str) -> str:
    """The study's name of a sampler given by name or alias; ValueError naming the known ones otherwise."""
    name = ALIASES.get(name, name)
    if name not in STUDY_SAMPLERS:
        raise ValueError(f"sampler: expected one of {', '.join(STUDY_SAMPLERS)}, got {name!r}")
    return name


DEFAULT_ROLLOUT_STEPS = 1000  # greedy rollout cap for environments without a time limit

Progress = Callable[[int], None]


@dataclass
class StudyConfig:
    """Knobs of the offline study; ``replaycore analyze`` takes its defaults from here."""

    transitions: int = 50_000
    batches: int = 5_000
    batch_size: int = 64
    seed: int = 0
    gamma: float = DEFAULTS["gamma"]
    step_size: float = 0.5  # the tabular learner's (not a network's learning rate: TrainConfig.lr)
    evaluations: int = 20
    observation: str = "symbolic"
    encoder: str = "exact"  # "exact" (ExactHash) or "projection" (RandomProjection, as in the thesis)
    fixed_layout: bool = False
    importance_weights: bool = False

    def __post_init__(self) -> None:
        for name in ("transitions", "batches", "batch_size", "evaluations"):
            setattr(self, name, positive_int(name, getattr(self, name)))
        if self.encoder not in ("exact", "projection"):
            raise ValueError(f"encoder: expected 'exact' or 'projection', got {self.encoder!r}")
        check_observation(self.observation)


@dataclass
class SamplerResult:
    env: str
    sampler: str
    stats: dict[str, DistributionStats]
    sorted_counts: dict[str, np.ndarray]  # replay counts, most replayed first
    counts_by_state: dict[int, int]  # state key -> replay count (for maps of small envs)
    curve_batches: np.ndarray
    goal_rate: np.ndarray  # NaN where the data never reached a positive-reward termination
    value_error: np.ndarray
    seconds: float

    def batches_to_goal_rate(self, level: float = 0.5) -> int | None:
        """First evaluated batch count at which the goal rate reached ``level`` (None: never)."""
        hits = np.flatnonzero(np.nan_to_num(self.goal_rate, nan=-1.0) >= level)
        return int(self.curve_batches[hits[0]]) if hits.size else None


@dataclass
class EnvStudy:
    env: str  # label: the short name, with "-fixed" for a single fixed MiniGrid layout
    env_id: str
    experience_summary: dict
    data_state_stats: DistributionStats  # the buffer's contents as a state distribution (eq. 4.25)
    data_state_sorted: np.ndarray
    results: list[SamplerResult] = field(default_factory=list)
    cell_keys: dict[tuple[int, int], int] | None = None  # U-maze: floor cell -> state key
    data_state_counts_by_key: dict[int, int] = field(default_factory=dict)  # U-maze only


def env_label(name: str, fixed_layout: bool) -> str:
    from replaycore.study.envs import resolve_env_id

    return f"{name}-fixed" if fixed_layout and resolve_env_id(name).startswith("MiniGrid-") else name


def _make_encoder(config: StudyConfig):
    return rc.ExactHash() if config.encoder == "exact" else rc.RandomProjection(seed=config.seed)


def _umaze_cell_keys(env, encoder) -> dict[tuple[int, int], int] | None:
    from replaycore.study.envs.umaze import UMazeEnv

    base = env.unwrapped
    if not isinstance(base, UMazeEnv):
        return None
    cells = base.floor_cells
    keys = encoder.encode(np.stack([base.observation_at(cell) for cell in cells]))
    return {cell: int(key) for cell, key in zip(cells, keys)}


@dataclass
class PreparedEnv:
    """What every sampler of one environment shares."""

    label: str
    env_id: str
    experience: Experience
    encoder: object
    mdp: EmpiricalMDP
    optimal_values: np.ndarray
    solvable: np.ndarray  # per start state: does the optimal greedy policy reach the goal
    rollout_steps: int
    cell_keys: dict | None


def prepare_env(name: str, config: StudyConfig, progress: Progress | None = None) -> PreparedEnv:
    """Collects the data set of one environment and solves its empirical MDP."""
    from replaycore.study.envs import make_env, resolve_env_id

    # --fixed-layout only concerns MiniGrid; other environments ignore it.
    fixed_layout = config.fixed_layout and resolve_env_id(name).startswith("MiniGrid-")
    env = make_env(name, seed=config.seed, observation=config.observation, fixed_layout=fixed_layout)
    experience = collect_random_experience(env, config.transitions, seed=config.seed, progress=progress)
    encoder = _make_encoder(config)
    state_keys = encoder.encode(experience.obs)
    next_keys = encoder.encode(experience.next_obs)
    mdp = EmpiricalMDP(
        state_keys,
        next_keys,
        experience.action,
        experience.reward,
        experience.terminated,
        experience.episode_start,
        experience.num_actions,
    )
    q_star = mdp.optimal_q(config.gamma)
    rollout_steps = experience.max_episode_steps or DEFAULT_ROLLOUT_STEPS
    solvable = mdp.greedy_rollouts(q_star, rollout_steps) if experience.goal_episodes else np.zeros(0, bool)
    return PreparedEnv(
        label=env_label(name, config.fixed_layout),
        env_id=resolve_env_id(name),
        experience=experience,
        encoder=encoder,
        mdp=mdp,
        optimal_values=mdp.state_values(q_star),
        solvable=solvable,
        rollout_steps=rollout_steps,
        cell_keys=_umaze_cell_keys(env, encoder),
    )


def fill_buffer(prepared: PreparedEnv, sampler: str, seed: int) -> rc.ReplayBuffer:
    """A fresh buffer of ``sampler`` holding the whole data set, oldest first."""
    buffer_name, options = STUDY_SAMPLERS[sampler_name(sampler)]
    exp = prepared.experience
    buffer = rc.make_buffer(
        buffer_name,
        capacity=len(exp),
        obs_shape=exp.obs.shape[1:],
        obs_dtype=exp.obs.dtype,
        seed=seed,
        encoder=prepared.encoder,
        **options,
    )
    buffer.add_batch(exp.obs, exp.action, exp.reward, exp.next_obs, exp.terminated, exp.truncated)
    return buffer


def run_sampler(
    prepared: PreparedEnv, sampler: str, config: StudyConfig, progress: Progress | None = None
) -> SamplerResult:
    """Replays the prepared data with one sampler; see the module docstring."""
    sampler = sampler_name(sampler)
    started = time.perf_counter()
    buffer = fill_buffer(prepared, sampler, config.seed)
    mdp, exp = prepared.mdp, prepared.experience
    learner = TabularQLearner(mdp.seen, gamma=config.gamma, step_size=config.step_size)
    has_data = mdp.has_data
    v_star = prepared.optimal_values[has_data]
    v_scale = max(float(np.abs(v_star).mean()), 1e-12)
    checkpoints = np.unique(np.linspace(0, config.batches, config.evaluations + 1).astype(int))
    goal_rate = np.full(checkpoints.size, np.nan)
    value_error = np.empty(checkpoints.size)
    # Samplers with priorities (PER, PSR, TER mixed with PER) anneal beta from 0.4 to 1 over the batches.
    beta = BetaSchedule(0.4, 1.0, max(config.batches - 1, 1))
    next_checkpoint = 0
    report_every = max(config.batches // 100, 1)

    def evaluate(slot: int) -> None:
        value_error[slot] = float(np.abs(learner.state_values()[has_data] - v_star).mean()) / v_scale
        if prepared.solvable.any():
            reached = mdp.greedy_rollouts(learner.q, prepared.rollout_steps)
            goal_rate[slot] = float((reached & prepared.solvable).sum() / prepared.solvable.sum())

    for b in range(config.batches + 1):
        if next_checkpoint < checkpoints.size and b == checkpoints[next_checkpoint]:
            evaluate(next_checkpoint)
            next_checkpoint += 1
        if b == config.batches:
            break
        beta.apply(buffer, b)
        batch = buffer.sample(config.batch_size)
        index = batch.index  # live indices; with no eviction, index i is row i of the data
        if b == 0 and not np.array_equal(buffer.state_keys(index), mdp.keys[mdp.state[index]]):
            raise RuntimeError("buffer state keys disagree with the encoder's keys of the data")
        td = learner.update(
            mdp.state[index],
            exp.action[index],
            exp.reward[index],
            mdp.next_state[index],
            exp.terminated[index],
            batch.weight if config.importance_weights else None,
        )
        buffer.update_priorities(index, td)
        if progress and (b + 1) % report_every == 0:
            progress(report_every)
    if progress:
        progress(config.batches - (config.batches // report_every) * report_every)

    stats: dict[str, DistributionStats] = {}
    sorted_counts: dict[str, np.ndarray] = {}
    for kind in KINDS:
        counts = buffer.replay_counts(kind)
        stats[kind] = describe(counts, kind)
        sorted_counts[kind] = np.sort(counts)[::-1].astype(np.int64)
    state_keys, state_counts = buffer.replay_keys("state"), buffer.replay_counts("state")
    counts_by_state = {int(k): int(c) for k, c in zip(state_keys, state_counts)} if prepared.cell_keys else {}
    return SamplerResult(
        env=prepared.label,
        sampler=sampler,
        stats=stats,
        sorted_counts=sorted_counts,
        counts_by_state=counts_by_state,
        curve_batches=checkpoints,
        goal_rate=goal_rate,
        value_error=value_error,
        seconds=time.perf_counter() - started,
    )


def study_env(
    name: str,
    samplers: list[str],
    config: StudyConfig,
    progress: Progress | None = None,
    *,
    replay_progress: Progress | None = None,
) -> EnvStudy:
    """Prepares one environment and runs every sampler on it.

    ``progress(n)`` is told of every ``n`` transitions collected and, unless
    ``replay_progress`` is given, of every ``n`` batches replayed; ``replay_progress(n)``
    reports the batches apart (a transition and a batch differ in cost by orders of magnitude).
    """
    if replay_progress is None:
        replay_progress = progress
    prepared = prepare_env(name, config, progress)
    exp = prepared.experience
    data_keys, data_counts = np.unique(prepared.mdp.state, return_counts=True)  # dense ids
    summary = dict(
        env=prepared.label,
        env_id=prepared.env_id,
        transitions=len(exp),
        episodes=exp.num_episodes,
        goal_episodes=exp.goal_episodes,
        states=int(prepared.mdp.has_data.sum()),
        state_actions=int(prepared.mdp.seen.sum()),
        deterministic=prepared.mdp.deterministic,
        start_states=int(prepared.mdp.start_states.size),
        solvable_starts=int(prepared.solvable.sum()),
    )
    study = EnvStudy(
        env=prepared.label,
        env_id=prepared.env_id,
        experience_summary=summary,
        data_state_stats=describe(data_counts, "state"),
        data_state_sorted=np.sort(data_counts)[::-1],
        cell_keys=prepared.cell_keys,
    )
    if prepared.cell_keys:
        study.data_state_counts_by_key = {int(prepared.mdp.keys[i]): int(c) for i, c in zip(data_keys, data_counts)}
    for sampler in samplers:
        study.results.append(run_sampler(prepared, sampler, config, replay_progress))
    return study
