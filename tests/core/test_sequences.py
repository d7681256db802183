"""Sequence sampling (ReplayBuffer.sample_sequences, cpp/replaycore/sequence_draws.hpp) against the
pure-Python reference model's windows: every field of every step, padding and mask at episode
ends, time-limit truncations and the envs' newest transitions, several envs interleaved, FIFO
eviction mid-episode, dict observations and stacked frames; the starts are the sampler's draws
(equal to sample()'s on a twin buffer, uniform for UER and over states for USR, proportional for
PER); replay counts, checkpoints and bad input."""

import copy
import pickle

import numpy as np
import pytest
from scipy import stats

import replaycore as rc
from tests.reference_model import ReferenceModel

SPEC = {"observation": ((4,), np.float32), "goal": ((2,), np.uint8)}
P_VALUE = 1e-3  # the statistical tests' threshold (fixed seeds: each outcome is deterministic)


class Streams:
    """`num_envs` envs stepping together: each env's obs is its previous next_obs until its
    episode ends (terminated or truncated at random), as a vector env adds them."""

    def __init__(self, num_envs, rng, p_end=0.12, dict_obs=False):
        self.num_envs, self.rng, self.p_end, self.dict_obs = num_envs, rng, p_end, dict_obs
        self.obs = [self.fresh() for _ in range(num_envs)]

    def fresh(self):
        if self.dict_obs:
            return {
                "observation": self.rng.random(4).astype(np.float32),
                "goal": self.rng.integers(0, 256, 2).astype(np.uint8),
            }
        return self.rng.random(3).astype(np.float32)

    def step(self, buffer, model):
        rows = []
        for env in range(self.num_envs):
            obs, nxt = self.obs[env], self.fresh()
            terminated = bool(self.rng.random() < self.p_end / 2)
            truncated = not terminated and bool(self.rng.random() < self.p_end / 2)
            action, reward = int(self.rng.integers(0, 5)), float(np.float32(self.rng.normal()))
            rows.append((obs, action, reward, nxt, terminated, truncated))
            model.add(0, action, 0, terminated, truncated, obs=obs, next_obs=nxt, reward=reward)
            self.obs[env] = self.fresh() if terminated or truncated else nxt
        if self.dict_obs:
            obs = {key: np.stack([row[0][key] for row in rows]) for key in SPEC}
            nxt = {key: np.stack([row[3][key] for row in rows]) for key in SPEC}
        else:
            obs, nxt = np.stack([row[0] for row in rows]), np.stack([row[3] for row in rows])
        buffer.add_batch(
            obs,
            np.array([row[1] for row in rows]),
            np.array([row[2] for row in rows], dtype=np.float32),
            nxt,
            np.array([row[4] for row in rows]),
            np.array([row[5] for row in rows]),
        )


def expect_rows(value, rows, mask):
    """`value` (B, T, ...) holds `rows` at the masked steps and zeros elsewhere."""
    assert np.array_equal(value[mask], np.asarray(rows).reshape(value[mask].shape))
    assert not np.any(value[~mask])


def check_against_model(sequences, model, steps, num_envs, dict_obs=False):
    batch = len(sequences.start)
    assert sequences.mask.shape == (batch, steps) and sequences.reward.shape == (batch, steps)
    expected_mask = np.zeros((batch, steps), dtype=bool)
    ids = []
    for row, start in enumerate(sequences.start.tolist()):
        window = model.sequence(start, steps, num_envs)
        assert all(model.oldest <= i < model.total for i in window)  # every returned step is live
        expected_mask[row, : len(window)] = True
        ids.extend(window)
    assert np.array_equal(sequences.mask, expected_mask)
    steps_of = [model.by_id(i) for i in ids]
    mask = sequences.mask
    expect_rows(sequences.action, [t.action for t in steps_of], mask)
    expect_rows(sequences.reward, np.array([t.reward for t in steps_of], dtype=np.float32), mask)
    expect_rows(sequences.terminated, [t.terminated for t in steps_of], mask)
    expect_rows(sequences.truncated, [t.truncated for t in steps_of], mask)
    if dict_obs:
        for key in SPEC:
            expect_rows(sequences.obs[key], [t.obs[key] for t in steps_of], mask)
            expect_rows(sequences.next_obs[key], [t.next_obs[key] for t in steps_of], mask)
    else:
        expect_rows(sequences.obs, [t.obs for t in steps_of], mask)
        expect_rows(sequences.next_obs, [t.next_obs for t in steps_of], mask)
    # A sequence stops only at an episode's last step or at its env's newest transition.
    for row in range(batch):
        valid = int(mask[row].sum())
        if valid < steps:
            last = model.by_id(int(sequences.start[row]) + (valid - 1) * num_envs)
            assert last.terminated or last.truncated or last.id + num_envs >= model.total


@pytest.mark.parametrize("num_envs", [1, 3])
@pytest.mark.parametrize("name", ["uer", "per", "usr", "usar", "psr"])
def test_sequences_equal_the_reference_windows_through_eviction(name, num_envs):
    rng = np.random.default_rng(10 + num_envs)
    buffer = rc.BUFFERS[name](48, 3, np.float32, seed=2, num_envs=num_envs)
    model = ReferenceModel(48)
    streams = Streams(num_envs, rng)
    for _ in range(3):
        streams.step(buffer, model)
    for round_ in range(60):  # well past the first evictions, mid-episode
        for _ in range(int(rng.integers(1, 6))):
            streams.step(buffer, model)
        length, burn_in = int(rng.integers(1, 9)), int(rng.integers(0, 4))
        sequences = buffer.sample_sequences(16, length, burn_in=burn_in)
        check_against_model(sequences, model, burn_in + length, num_envs)
        if name == "per" and round_ % 5 == 0:  # priorities change the draws, never the windows
            buffer.update_priorities(sequences.start, rng.random(16))
    assert buffer.total_added > 3 * buffer.capacity


def test_dict_observations():
    rng = np.random.default_rng(3)
    buffer = rc.UniformReplay(40, obs_spec=SPEC, num_envs=2, seed=4)
    model = ReferenceModel(40)
    streams = Streams(2, rng, dict_obs=True)
    for _ in range(70):
        streams.step(buffer, model)
        if buffer.total_added >= 4:
            sequences = buffer.sample_sequences(8, 5, burn_in=2)
            assert sequences.obs["observation"].shape == (8, 7, 4) and sequences.obs["goal"].dtype == np.uint8
            check_against_model(sequences, model, 7, 2, dict_obs=True)


def test_stacked_frames_read_as_get_reads_them():
    rng = np.random.default_rng(8)
    buffer = rc.UniformReplay(30, (3, 2, 2), np.uint8, seed=1, frame_stack=3)
    frames = [rng.integers(0, 256, (2, 2), dtype=np.uint8) for _ in range(3)]
    for step in range(50):
        new = rng.integers(0, 256, (2, 2), dtype=np.uint8)
        ended = step % 11 == 10
        buffer.add(np.stack(frames), 0, 0.0, np.stack(frames[1:] + [new]), ended)
        frames = [new] * 3 if ended else frames[1:] + [new]
    sequences = buffer.sample_sequences(20, 6)
    for row in range(20):
        valid = int(sequences.mask[row].sum())
        stored = buffer.get(int(sequences.start[row]) + np.arange(valid))
        assert np.array_equal(sequences.obs[row, :valid], stored.obs)
        assert np.array_equal(sequences.next_obs[row, :valid], stored.next_obs)
        assert not sequences.obs[row, valid:].any()


def test_a_time_limit_ends_a_sequence_and_keeps_its_flag():
    buffer = rc.UniformReplay(20, 1, np.float32, seed=0)
    for t in range(8):
        buffer.add([t], t, float(t), [t + 1], False, truncated=t == 3)
    sequences = buffer.sample_sequences(64, 6)
    for row, start in enumerate(sequences.start.tolist()):
        end = 3 if start <= 3 else 7
        valid = min(6, end - start + 1)
        assert sequences.mask[row].tolist() == [True] * valid + [False] * (6 - valid)
        assert sequences.action[row, :valid].tolist() == list(range(start, start + valid))
        assert sequences.truncated[row, valid - 1] == (start + valid - 1 == 3)
        assert not sequences.terminated[row].any()


@pytest.mark.parametrize("name", ["uer", "per", "usr", "usar", "psr"])
def test_starts_and_weights_are_the_samplers_draws(name):
    """The starts are drawn exactly as sample() draws transitions: on twin buffers (same seed and
    adds), sample_sequences' starts and weights equal sample()'s index and weight."""
    rng = np.random.default_rng(0)
    twins = [rc.BUFFERS[name](64, 3, np.float32, seed=9, num_envs=2) for _ in range(2)]
    models = [ReferenceModel(64) for _ in range(2)]
    streams = [Streams(2, np.random.default_rng(5)) for _ in range(2)]
    for _ in range(3):
        for _ in range(30):
            for buffer, model, stream in zip(twins, models, streams):
                stream.step(buffer, model)
        sequences = twins[0].sample_sequences(32, 4)
        batch = twins[1].sample(32)
        assert np.array_equal(sequences.start, batch.index)
        assert np.array_equal(sequences.weight, batch.weight)
        if twins[0].has_priorities:
            errors = rng.random(32)
            for buffer in twins:
                buffer.update_priorities(batch.index, errors)


def test_uniform_starts_are_uniform_over_live_transitions():
    buffer = rc.UniformReplay(50, 1, np.float32, seed=3, num_envs=2)
    for t in range(130):  # evicted past the capacity
        obs = np.full((2, 1), t, dtype=np.float32)
        buffer.add_batch(obs, [0, 0], [0.0, 0.0], obs + 1, [t % 7 == 6] * 2)
    starts = np.concatenate([buffer.sample_sequences(1000, 5).start for _ in range(40)])
    assert starts.min() >= buffer.oldest_index
    counts = np.bincount(starts - buffer.oldest_index, minlength=len(buffer))
    assert stats.chisquare(counts).pvalue > P_VALUE


def test_uniform_state_starts_are_uniform_over_states():
    # Ten states with very unequal numbers of transitions: USR's starts are uniform over states.
    buffer = rc.UniformStateReplay(200, 1, np.float32, seed=6, encoder=rc.ExactHash())
    rng = np.random.default_rng(1)
    weights = np.arange(1, 11) ** 2 / np.sum(np.arange(1, 11) ** 2)
    for step in range(200):
        state = float(step if step < 10 else rng.choice(10, p=weights))  # each state at least once
        buffer.add([state], 0, 0.0, [state], rng.random() < 0.1)
    assert buffer.num_states == 10
    sequences = [buffer.sample_sequences(1000, 3) for _ in range(20)]
    states = np.concatenate([s.obs[:, 0, 0] for s in sequences]).astype(int)
    counts = np.bincount(states, minlength=10)
    assert stats.chisquare(counts).pvalue > P_VALUE
    # Within a state, its transitions uniformly: the most frequent state's starts.
    starts = np.concatenate([s.start for s in sequences])[states == 9]
    assert stats.chisquare(np.unique(starts, return_counts=True)[1]).pvalue > P_VALUE


def test_prioritized_starts_follow_the_start_priorities():
    buffer = rc.PrioritizedReplay(40, 1, np.float32, seed=2, alpha=1.0)
    for t in range(40):
        buffer.add([t], 0, 0.0, [t + 1], t % 9 == 8)
    live = np.arange(buffer.oldest_index, buffer.total_added)
    priorities = np.random.default_rng(4).uniform(0.5, 5.0, live.size)
    buffer.update_priorities(live, priorities)
    starts = np.concatenate([buffer.sample_sequences(1000, 4).start for _ in range(40)])
    counts = np.bincount(starts, minlength=40)
    expected = (priorities + 1e-6) / np.sum(priorities + 1e-6) * starts.size
    assert stats.chisquare(counts, expected).pvalue > P_VALUE


def test_replay_counts_count_every_valid_step():
    buffer = rc.UniformStateReplay(30, 1, np.float32, seed=1, encoder=rc.ExactHash())
    for t in range(45):
        buffer.add([t % 4], 0, 0.0, [t % 4], t % 6 == 5)
    sequences = buffer.sample_sequences(50, 4, burn_in=1)
    steps = (sequences.start[:, None] + np.arange(5))[sequences.mask]
    expected = np.bincount(steps - buffer.oldest_index, minlength=len(buffer))
    assert np.array_equal(buffer.replay_counts("transition"), expected)
    assert buffer.replay_counts("state").sum() == sequences.mask.sum()


def test_a_checkpoint_round_trip_gives_the_same_sequences():
    rng = np.random.default_rng(7)
    buffer = rc.PrioritizedStateReplay(40, 3, np.float32, seed=5, num_envs=2)
    model = ReferenceModel(40)
    streams = Streams(2, rng)
    for _ in range(35):
        streams.step(buffer, model)
    buffer.sample_sequences(8, 3)  # the episode index exists before the save, and is not saved
    loaded = pickle.loads(pickle.dumps(buffer))
    twin_streams, twin_model = copy.deepcopy(streams), copy.deepcopy(model)
    for _ in range(5):
        a, b = buffer.sample_sequences(16, 5, burn_in=2), loaded.sample_sequences(16, 5, burn_in=2)
        for x, y in zip(a, b):
            assert np.array_equal(x, y)
        check_against_model(b, twin_model, 7, 2)
        for _ in range(4):  # the same adds to both, evicting
            streams.step(buffer, model)
            twin_streams.step(loaded, twin_model)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"length": 0}, ValueError, "length: expected an integer >= 1, got 0"),
        ({"length": 2.5}, TypeError, "length: expected an integer, got"),
        ({"burn_in": -1}, ValueError, "burn_in: expected an integer >= 0"),
        ({"burn_in": "2"}, TypeError, "burn_in: expected an integer"),
        ({"batch_size": 0}, ValueError, "batch_size: expected an integer in [1,"),
        ({"length": 15, "burn_in": 6}, ValueError, "length: expected burn_in + length <= capacity (20)"),
    ],
)
def test_bad_arguments_are_refused_before_anything_is_drawn(kwargs, error, message):
    twins = [rc.UniformReplay(20, 1, np.float32, seed=3) for _ in range(2)]
    for buffer in twins:
        for t in range(25):
            buffer.add([t], 0, 0.0, [t + 1], False)
    arguments = {"batch_size": 4, "length": 3, **kwargs}
    with pytest.raises(error) as raised:
        twins[0].sample_sequences(**arguments)
    assert str(raised.value).startswith(message)
    assert "\n" not in str(raised.value)
    assert np.array_equal(twins[0].sample(8).index, twins[1].sample(8).index)  # the RNG did not move


def test_an_empty_buffer_and_ter_are_refused():
    with pytest.raises(ValueError, match="empty buffer"):
        rc.UniformReplay(20, 1, np.float32, seed=3).sample_sequences(4, 3)
    ter = rc.TopologicalReplay(20, 1, np.float32, seed=3)
    ter.add([0], 0, 0.0, [1], True)
    with pytest.raises(ValueError, match=r"^sampler: sequences are not defined for 'topological' \(TER\)") as raised:
        ter.sample_sequences(4, 3)
    # The refusal the server and the r2d2 agent quote is the one the core raises; TER alone has one.
    assert str(raised.value) == f"sampler: {rc.TopologicalReplay.sequences_refusal()}; use another sampler"
    assert [row.name for row in rc.SAMPLERS if row.cls.sequences_refusal() is not None] == ["ter"]


def test_device_gives_tensors_and_keeps_start_numpy():
    torch = pytest.importorskip("torch")
    buffer = rc.UniformReplay(20, obs_spec=SPEC, seed=1)
    for t in range(12):
        obs = {"observation": np.full(4, t, np.float32), "goal": np.zeros(2, np.uint8)}
        buffer.add(obs, 0, 1.0, obs, t % 5 == 4)
    sequences = buffer.sample_sequences(3, 4, device="cpu")
    assert isinstance(sequences, rc.SequenceBatch) and isinstance(sequences.start, np.ndarray)
    assert isinstance(sequences.obs["observation"], torch.Tensor) and sequences.mask.dtype == torch.bool
    assert tuple(sequences.obs["observation"].shape) == (3, 4, 4)
    with pytest.raises(ValueError, match="device="):
        buffer.sample_sequences(3, 4, device="nonsense")


@pytest.mark.parametrize("name", ["per", "psr"])
def test_sequence_priorities_are_r2d2s_mix_of_max_and_mean(name):
    buffer = rc.BUFFERS[name](60, 1, np.float32, seed=4)
    for t in range(60):
        buffer.add([t % 7], 0, 0.0, [t % 7], t % 13 == 12)
    rng = np.random.default_rng(2)
    sequences = buffer.sample_sequences(64, 6, burn_in=2)
    trained = sequences.mask[:, 2:]
    _, rows = np.unique(sequences.start, return_index=True)  # distinct starts
    rows = rows[trained[rows].any(axis=1)]  # rows whose episode goes past the burn-in
    assert rows.size > 20
    starts = sequences.start[rows]
    errors = rng.normal(size=(64, 6))
    errors[~trained] = np.nan  # ignored where masked out
    buffer.update_sequence_priorities(starts, errors[rows], trained[rows], eta=0.9)
    eps = buffer.priorities.eps
    expected = [0.9 * m[v].max() + 0.1 * m[v].mean() + eps for m, v in zip(np.abs(errors[rows]), trained[rows])]
    assert np.allclose(buffer.priorities.values(starts), expected, rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"eta": 1.5}, ValueError, "eta: expected a real number in [0, 1], got 1.5"),
        ({"eta": "x"}, TypeError, "eta: expected a real number"),
        ({"td_error": np.zeros(4)}, ValueError, "td_error: expected a real (batch, steps) array"),
        ({"start": np.arange(3)}, ValueError, "start: expected shape (4,)"),
        ({"mask": np.ones((4, 3), dtype=int)}, TypeError, "mask: expected a bool array"),
        ({"mask": np.zeros((4, 3), dtype=bool)}, ValueError, "mask: expected at least one true step per row, row 0"),
        ({"start": np.array([0, 1, 2, 999])}, ValueError, "index 999 (position 3) is not a live transition"),
    ],
)
def test_bad_sequence_priorities_change_nothing(kwargs, error, message):
    buffer = rc.PrioritizedReplay(20, 1, np.float32, seed=1)
    for t in range(20):
        buffer.add([t], 0, 0.0, [t], False)
    before = buffer.priorities.values(np.arange(20))
    arguments = {"start": np.arange(4), "td_error": np.ones((4, 3)), **kwargs}
    with pytest.raises(error) as raised:
        buffer.update_sequence_priorities(**arguments)
    assert str(raised.value).startswith(message)
    assert np.array_equal(buffer.priorities.values(np.arange(20)), before)


@pytest.mark.parametrize("name", ["per", "psr"])
def test_a_start_given_twice_takes_its_last_rows_priority(name):
    buffer = rc.BUFFERS[name](20, 1, np.float32, seed=1)
    for t in range(20):
        buffer.add([t], 0, 0.0, [t], False)
    buffer.update_sequence_priorities([5, 5], [[1.0, 3.0], [2.0, 2.0]], eta=0.5)
    assert buffer.priorities.values([5])[0] == pytest.approx(2.0 + buffer.priorities.eps, rel=1e-12)
