"""replaycore.sb3.HerReplayBuffer and replaycore.HindsightSampler against SB3's HerReplayBuffer.

On the same data (two envs interleaved, finished episodes of lengths 1 to 9): the goals each
strategy draws, as the distribution of the goal's offset within its episode, compared with a
chi-square test with SB3's draws and with the exact distribution; the relabeled fraction; the
rewards recomputed exactly. Then what SB3 does not do: an episode partly evicted (goals only from
its live steps, uniform over them), the episode in progress (never a goal beyond its newest
step), the relabeling on every sampler with importance weights, the plain API, and bad input.
SB3 models training with the buffer and its checkpoints: test_sb3_her_training.py.

Statistical tests: fixed seeds, and a test fails at p < 1e-4 (a false alarm about once in ten
thousand seeds); the sample sizes (about 8,000 relabeled rows) give such a test power against
an offset distribution that differs by a few percent.
"""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
scipy_stats = pytest.importorskip("scipy.stats")
import gymnasium as gym  # noqa: E402
from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402
from stable_baselines3.her import GoalSelectionStrategy  # noqa: E402
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer as SB3Her  # noqa: E402

import replaycore as rc  # noqa: E402
from replaycore.sb3 import HerReplayBuffer, WeightedDictReplayBufferSamples  # noqa: E402

P_MIN = 1e-4
SPACE = spaces.Dict(
    {
        "observation": spaces.Box(-1e6, 1e6, (10,), np.float32),
        "achieved_goal": spaces.Box(-1e6, 1e6, (3,), np.float32),
        "desired_goal": spaces.Box(-1e6, 1e6, (3,), np.float32),
    }
)
ACTIONS = spaces.Box(-1, 1, (2,), np.float32)
STORED_REWARD = 7.0


class GoalEnv(gym.Env):
    """Only compute_reward matters here: a deterministic function of both goals, per row."""

    observation_space = SPACE
    action_space = ACTIONS

    def reset(self, *, seed=None, options=None):
        return {key: np.zeros(s.shape, np.float32) for key, s in SPACE.spaces.items()}, {}

    def step(self, action):
        obs, _ = self.reset()
        return obs, 0.0, False, False, {}

    def compute_reward(self, achieved_goal, desired_goal, info):
        return (achieved_goal[..., 0] * 100.0 + achieved_goal[..., 1] - desired_goal[..., 2]).astype(np.float32)


def vec_env():
    return DummyVecEnv([GoalEnv])


def episode_rows(lengths_per_env, seed=0, unfinished_last=False):
    """Steps of len(lengths_per_env) envs interleaved, each env running its episodes back to back.

    Step s of episode e: observation[:2] = (e, s), next achieved_goal = (e, s + 1, 0), desired
    goal (1000 + e, 0, 0): a relabeled row's goal tells its episode and step. Episodes end by
    termination or, every third, by a time limit. Returns per-step dicts for SB3's add().
    """
    rng = np.random.default_rng(seed)
    n_envs = len(lengths_per_env)
    # Each env's flat list of (episode id, step, length).
    plans, next_id = [], 0
    for lengths in lengths_per_env:
        plan = []
        for length in lengths:
            plan += [(next_id, s, length) for s in range(length)]
            next_id += 1
        plans.append(plan)
    steps = min(len(p) for p in plans)
    rows = []
    for i in range(steps):
        obs = {key: np.zeros((n_envs, *s.shape), np.float32) for key, s in SPACE.spaces.items()}
        nxt = {key: np.zeros((n_envs, *s.shape), np.float32) for key, s in SPACE.spaces.items()}
        done = np.zeros(n_envs, np.float32)
        infos = []
        for env in range(n_envs):
            e, s, length = plans[env][i]
            obs["observation"][env, :2] = (e, s)
            obs["observation"][env, 2:] = rng.random(8)
            obs["achieved_goal"][env] = (e, s, 0)
            nxt["observation"][env, :2] = (e, s + 1)
            nxt["achieved_goal"][env] = (e, s + 1, 0)
            obs["desired_goal"][env] = nxt["desired_goal"][env] = (1000 + e, 0, 0)
            last = s == length - 1 and not (unfinished_last and i == steps - 1)
            done[env] = float(last)
            infos.append({"TimeLimit.truncated": bool(last and e % 3 == 2), "step": s})
        rows.append((obs, nxt, rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32), done, infos))
    return rows


LENGTHS = [[1, 5, 9, 3, 7, 2, 8, 4, 6] * 3, [6, 2, 9, 4, 1, 8, 3, 7, 5] * 3]  # 135 steps per env


def fill(buffer, rows):
    for obs, nxt, action, done, infos in rows:
        buffer.add(obs, nxt, action, np.full(len(done), STORED_REWARD, np.float32), done, infos)


def relabeled(samples):
    """(episode, transition step, goal step, reward) of the relabeled rows of SB3-style samples."""
    obs = samples.observations["observation"].numpy()
    goal = samples.observations["desired_goal"].numpy()
    rows = goal[:, 0] < 1000
    assert np.array_equal(goal, samples.next_observations["desired_goal"].numpy())
    return obs[rows, 0], obs[rows, 1], goal[rows, 1] - 1, samples.rewards.numpy()[rows, 0], goal[rows, 0], rows


def offsets(buffer, strategy, batches=40, batch_size=256):
    out = []
    for _ in range(batches):
        samples = buffer.sample(batch_size)
        episode, step, goal_step, reward, goal_episode, rows = relabeled(samples)
        assert rows.sum() == int(buffer.her_ratio * batch_size)  # SB3's count: 204 of 256
        assert np.array_equal(goal_episode, episode)  # never another episode, nor another env's
        expected = GoalEnv().compute_reward(
            samples.next_observations["achieved_goal"].numpy()[rows],
            samples.observations["desired_goal"].numpy()[rows],
            {},
        )
        assert np.array_equal(reward, expected)  # recomputed exactly, float32
        assert np.all(samples.rewards.numpy()[~rows, 0] == STORED_REWARD)  # the others as stored
        out.append(goal_step - step if strategy == "future" else goal_step)
    return np.concatenate(out).astype(int)


def exact_distribution(strategy, lengths_per_env):
    """P(offset) for a transition drawn uniformly from the finished episodes (offset: the goal's
    step minus the transition's for "future", the goal's step for the others)."""
    probabilities = np.zeros(max(max(lengths) for lengths in lengths_per_env))
    count = 0
    for lengths in lengths_per_env:
        for length in lengths:
            for s in range(length):
                count += 1
                if strategy == "future":
                    probabilities[: length - s] += 1.0 / (length - s)
                elif strategy == "final":
                    probabilities[length - 1] += 1.0
                else:
                    probabilities[:length] += 1.0 / length
    return probabilities / count


@pytest.mark.parametrize("strategy", ["future", "episode", "final"])
def test_goals_match_sb3_per_strategy(strategy):
    rows = episode_rows(LENGTHS)
    ours = HerReplayBuffer(
        1000, SPACE, ACTIONS, vec_env(), n_envs=2, goal_selection_strategy=strategy, copy_info_dict=True, seed=4
    )
    theirs = SB3Her(1000, SPACE, ACTIONS, vec_env(), n_envs=2, goal_selection_strategy=strategy)
    fill(ours, rows)
    fill(theirs, rows)
    np.random.seed(0)
    ours_offsets, sb3_offsets = offsets(ours, strategy), offsets(theirs, strategy)
    size = max(ours_offsets.max(), sb3_offsets.max()) + 1
    table = np.array([np.bincount(ours_offsets, minlength=size), np.bincount(sb3_offsets, minlength=size)])
    assert scipy_stats.chi2_contingency(table).pvalue > P_MIN
    expected = exact_distribution(strategy, LENGTHS) * len(ours_offsets)
    assert scipy_stats.chisquare(np.bincount(ours_offsets, minlength=len(expected)), expected).pvalue > P_MIN


def test_final_is_the_last_step_of_the_episode():
    rows = episode_rows(LENGTHS)
    ours = HerReplayBuffer(1000, SPACE, ACTIONS, vec_env(), n_envs=2, goal_selection_strategy="final", seed=1)
    fill(ours, rows)
    length_of = {}
    for obs, *_ in rows:
        for e, s in obs["observation"][:, :2]:
            length_of[int(e)] = max(length_of.get(int(e), 0), int(s) + 1)
    for _ in range(5):
        episode, step, goal_step, *_ = relabeled(ours.sample(256))
        assert all(g == length_of[int(e)] - 1 for e, g in zip(episode, goal_step))


def test_enum_strategy_and_her_ratio_follow_sb3():
    ours = HerReplayBuffer(
        100, SPACE, ACTIONS, vec_env(), n_sampled_goal=2, goal_selection_strategy=GoalSelectionStrategy.EPISODE
    )
    assert ours.goal_selection_strategy is GoalSelectionStrategy.EPISODE
    assert ours.her_ratio == SB3Her(100, SPACE, ACTIONS, vec_env(), n_sampled_goal=2).her_ratio
    assert isinstance(ours, SB3Her)  # so SB3's algorithms hand it the env


def test_a_partly_evicted_episode_draws_goals_from_its_live_steps_only():
    # One env, one long episode of 60 steps then a short one; capacity 30 keeps steps 34..59 of
    # the long one (and the 4 of the short): goals of "episode" are uniform over 26 live steps.
    rows = episode_rows([[60, 4]])
    ours = HerReplayBuffer(30, SPACE, ACTIONS, vec_env(), goal_selection_strategy="episode", seed=2)
    fill(ours, rows)
    goals = []
    for _ in range(40):
        episode, step, goal_step, *_ = relabeled(ours.sample(256))
        long = episode == 0
        assert np.all(step[long] >= 34)
        goals.append(goal_step[long])
    goals = np.concatenate(goals).astype(int)
    assert goals.min() >= 34 and goals.max() == 59
    counts = np.bincount(goals - 34, minlength=26)
    assert scipy_stats.chisquare(counts).pvalue > P_MIN


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_the_episode_in_progress_never_gets_a_goal_beyond_its_newest_step(strategy):
    rows = episode_rows([[5, 40], [3, 40]], unfinished_last=True)  # both envs mid-episode at step 35
    ours = HerReplayBuffer(500, SPACE, ACTIONS, vec_env(), n_envs=2, goal_selection_strategy=strategy, seed=3)
    fill(ours, rows[:20])
    for stop in (20, 30, len(rows)):
        fill(ours, rows[len(ours.replaycore_buffer) // 2 : stop])
        newest = {int(e): int(s) for e, s in rows[stop - 1][0]["observation"][:, :2]}  # (episode -> step)
        seen = 0
        for _ in range(20):
            episode, step, goal_step, *_ = relabeled(ours.sample(128))
            for e, g in zip(episode.astype(int), goal_step.astype(int)):
                if e in newest:
                    assert g <= newest[e]
                    seen += g == newest[e]
        assert seen > 0  # the newest step itself is drawn


@pytest.mark.parametrize("sampler", sorted(rc.BUFFERS))
def test_every_sampler_relabels_with_its_weights(sampler):
    rows = episode_rows(LENGTHS)
    discrete = spaces.Discrete(3)
    ours = HerReplayBuffer(1000, SPACE, discrete, vec_env(), n_envs=2, sampler=sampler, seed=5)
    for obs, nxt, _, done, infos in rows:
        ours.add(obs, nxt, np.array([1, 2]), np.full(2, STORED_REWARD, np.float32), done, infos)
    samples = ours.sample(256)
    assert isinstance(samples, WeightedDictReplayBufferSamples)
    episode, step, goal_step, reward, goal_episode, _ = relabeled(samples)
    assert len(episode) == 204 and np.array_equal(episode, goal_episode) and np.all(goal_step >= step)
    assert samples.weights.shape == (256, 1)
    if ours.prioritized:
        ours.update_priorities(samples.indices, np.linspace(0, 2, 256))
        assert not np.allclose(ours.sample(256).weights.numpy(), 1.0)  # importance weights, not ones


def test_plain_api_relabels_a_replaycore_buffer():
    spec = {key: (s.shape, np.float32) for key, s in SPACE.spaces.items()}
    buffer = rc.PrioritizedReplay(1000, obs_spec=spec, num_envs=2, action_shape=(2,), action_dtype=np.float32, seed=0)
    for obs, nxt, action, done, infos in episode_rows(LENGTHS):
        truncated = np.array([i["TimeLimit.truncated"] for i in infos])
        terminated = done.astype(bool) & ~truncated
        buffer.add_batch(obs, action, np.full(2, STORED_REWARD), nxt, terminated, truncated)
    calls = []

    def compute_reward(achieved, desired, infos):
        calls.append(len(achieved))
        return GoalEnv().compute_reward(achieved, desired, infos)

    her = rc.HindsightSampler(buffer, compute_reward, n_sampled_goal=4, goal_selection_strategy="future")
    batch, goals = her.sample_relabeled(256)
    assert calls == [204]  # one vectorised call per batch, with the relabeled rows
    rows = goals >= 0
    assert rows.sum() == 204
    np.testing.assert_array_equal(
        batch.obs["desired_goal"][rows, 1] - 1,
        batch.obs["observation"][rows, 1] + (goals[rows] - batch.index[rows]) // 2,
    )
    assert np.all(batch.reward[~rows] == STORED_REWARD)
    before = buffer.replay_counts().sum()
    her.sample(64)
    assert buffer.replay_counts().sum() == before + 64  # one count per drawn row, none for goals


def test_same_seed_same_relabeled_batches():
    rows = episode_rows(LENGTHS)
    a, b = (HerReplayBuffer(1000, SPACE, ACTIONS, vec_env(), n_envs=2, sampler="per", seed=9) for _ in range(2))
    fill(a, rows)
    fill(b, rows)
    for _ in range(3):
        x, y = a.sample(64), b.sample(64)
        assert np.array_equal(x.rewards.numpy(), y.rewards.numpy())
        assert np.array_equal(x.observations["desired_goal"].numpy(), y.observations["desired_goal"].numpy())


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(goal_selection_strategy="bogus"), ValueError, "goal_selection_strategy: expected 'future'"),
        (dict(goal_selection_strategy=3), TypeError, "goal_selection_strategy"),
        (dict(sampler="xyz"), ValueError, "sampler: expected one of 'uer'"),
        (dict(sampler=3), TypeError, "sampler"),
        (dict(n_steps=3), ValueError, "n_steps: hindsight"),
        (dict(n_sampled_goal=-1), ValueError, "n_sampled_goal"),
        (dict(n_sampled_goal=1.5), TypeError, "n_sampled_goal"),
    ],
)
def test_bad_arguments_are_refused_naming_them(kwargs, error, match):
    with pytest.raises(error, match=match):
        HerReplayBuffer(100, SPACE, ACTIONS, vec_env(), **kwargs)


def test_spaces_without_goals_are_refused():
    with pytest.raises(TypeError, match="observation_space: expected a gymnasium spaces.Dict"):
        HerReplayBuffer(100, spaces.Box(0, 1, (3,)), ACTIONS, vec_env())
    no_desired = spaces.Dict({"observation": SPACE["observation"], "achieved_goal": SPACE["achieved_goal"]})
    with pytest.raises(ValueError, match="missing 'desired_goal'"):
        HerReplayBuffer(100, no_desired, ACTIONS, vec_env())


def test_plain_api_bad_input():
    arrays = rc.UniformReplay(10, obs_shape=(3,), obs_dtype=np.float32)
    with pytest.raises(ValueError, match="buffer: expected a buffer with dict observations"):
        rc.HindsightSampler(arrays, GoalEnv().compute_reward)
    spec = {key: (s.shape, np.float32) for key, s in SPACE.spaces.items()}
    buffer = rc.UniformReplay(10, obs_spec=spec)
    with pytest.raises(ValueError, match="desired_goal_key: expected one of"):
        rc.HindsightSampler(buffer, GoalEnv().compute_reward, desired_goal_key="goal")
    with pytest.raises(TypeError, match="compute_reward: expected a callable"):
        rc.HindsightSampler(buffer, None)
    with pytest.raises(ValueError, match="n_step=1"):
        rc.HindsightSampler(rc.UniformReplay(10, obs_spec=spec, n_step=3), GoalEnv().compute_reward)
    her = rc.HindsightSampler(buffer, GoalEnv().compute_reward)
    with pytest.raises(ValueError, match="empty buffer"):
        her.sample(8)


class InfoRewardEnv(GoalEnv):
    """A reward that is the step its info dict names: shows which info each row was given."""

    def compute_reward(self, achieved_goal, desired_goal, info):
        return np.array([i.get("step", -1) for i in info], np.float32)


def test_copy_info_dict_passes_each_relabeled_rows_own_info():
    rows = episode_rows(LENGTHS)
    ours = HerReplayBuffer(1000, SPACE, ACTIONS, DummyVecEnv([InfoRewardEnv]), n_envs=2, copy_info_dict=True, seed=6)
    fill(ours, rows)
    samples = ours.sample(256)
    *_, rows_relabeled = relabeled(samples)
    step = samples.observations["observation"].numpy()[:, 1]
    np.testing.assert_array_equal(samples.rewards.numpy()[rows_relabeled, 0], step[rows_relabeled])
    without = HerReplayBuffer(1000, SPACE, ACTIONS, DummyVecEnv([InfoRewardEnv]), n_envs=2, seed=6)
    fill(without, rows)
    samples = without.sample(256)
    *_, rows_relabeled = relabeled(samples)
    assert np.all(samples.rewards.numpy()[rows_relabeled, 0] == -1)  # empty dicts, as SB3 passes
