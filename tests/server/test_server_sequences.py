"""Sequences through the replay server (``server.sequences``) on a local Ray cluster.

Two writers of two envs each write episodes of varied lengths, interleaved in small chunks;
row (w, e, t) encodes itself (tests/_server_streams.py), so every step of a sampled sequence
can be matched against the stream it must come from.
"""

from __future__ import annotations

import numpy as np
import pytest

ray = pytest.importorskip("ray")

import replaycore.server as rs  # noqa: E402
from _server_streams import OBS_SHAPE, decode, encode, reward_of, workers_import_this_module  # noqa: E402

WRITERS, ENVS, STEPS = 2, 2, 120


@pytest.fixture(scope="module", autouse=True)
def local_cluster():
    with workers_import_this_module():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        yield
        ray.shutdown()


def episode_ends(w: int, e: int) -> np.ndarray:
    """Step t of env e of writer w is terminated: episodes of 3 to 29 steps, from a fixed seed."""
    lengths = np.random.default_rng(10 * w + e).integers(3, 30, STEPS)
    ends = np.zeros(STEPS, bool)
    ends[np.cumsum(lengths)[np.cumsum(lengths) <= STEPS] - 1] = True
    return ends


def write_streams(server, chunk_size: int = 8) -> None:
    """Both writers' streams, step by step, so that their chunks interleave in the server;
    ``close`` sends each env's unfinished episode with its last row truncated."""
    writers = [server.writer(num_envs=ENVS, chunk_size=chunk_size) for _ in range(WRITERS)]
    ends = {(w, e): episode_ends(w, e) for w in range(WRITERS) for e in range(ENVS)}
    for t in range(STEPS):
        for w, writer in enumerate(writers):
            envs = np.arange(ENVS)
            writer.add_batch(
                np.concatenate([encode(w, e, t) for e in envs]),
                np.full(ENVS, t % 3, np.int64),
                reward_of(w, envs, t),
                np.concatenate([encode(w, e, t + 1) for e in envs]),
                np.array([ends[w, e][t] for e in envs]),
            )
    for writer in writers:
        writer.close()


def check_sequences(seq, steps: int) -> None:
    """Every row follows its start's env step by step up to its episode's end (terminated, or
    truncated at the stream's last step), and is zeros with mask false after it."""
    rows = len(seq.start)
    assert seq.obs.shape == (rows, steps, *OBS_SHAPE) and seq.mask.shape == (rows, steps)
    assert seq.mask[:, 0].all()
    for b in range(rows):
        w, e, t = (int(v[0]) for v in decode(seq.obs[b, :1]))
        ends = episode_ends(w, e)
        ends[-1] = True  # close() truncates the unfinished episode
        last = t + int(np.argmax(ends[t:]))  # the episode's last step
        valid = min(steps, last - t + 1)
        np.testing.assert_array_equal(seq.mask[b], np.arange(steps) < valid)
        along = t + np.arange(valid)
        np.testing.assert_array_equal(seq.obs[b, :valid], encode(w, e, along))
        np.testing.assert_array_equal(seq.next_obs[b, :valid], encode(w, e, along + 1))
        np.testing.assert_array_equal(seq.reward[b, :valid], reward_of(w, e, along).astype(np.float32))
        np.testing.assert_array_equal(seq.action[b, :valid], along % 3)
        np.testing.assert_array_equal(seq.terminated[b, :valid], episode_ends(w, e)[along])
        np.testing.assert_array_equal(seq.truncated[b, :valid], (along == STEPS - 1) & ~episode_ends(w, e)[along])
        assert not seq.obs[b, valid:].any() and not seq.reward[b, valid:].any()


def test_sequences_through_the_stream_follow_each_env_up_to_its_episode_end():
    server = rs.ReplayServer("usr", capacity=4_000, obs_shape=OBS_SHAPE, seed=0, sequences=True, num_cpus=0)
    write_streams(server)
    assert len(server) == WRITERS * ENVS * STEPS
    with server.sequences(16, length=12, burn_in=4, prefetch=2) as stream:
        assert (stream.batch_size, stream.length, stream.burn_in) == (16, 12, 4)
        batches = [stream.sample() for _ in range(5)]
    for seq in batches:
        check_sequences(seq, 16)
    assert any(not seq.mask.all() for seq in batches)  # some sequences reach an episode's end
    check_sequences(server.sample_sequences(32, 20), 20)  # the one-call form
    with server.sequences(16, length=12, burn_in=4, pad=False, prefetch=1) as stream:  # whole sequences only
        whole = stream.sample()
    assert whole.mask.all()
    check_sequences(whole, 16)


def test_the_limiter_counts_the_valid_steps_and_admits_a_request_for_the_most_it_can_replay():
    # A request of 8 sequences of 10 steps may replay 80 transitions; the counter moves by
    # what each batch replayed.
    limiter = rs.SampleToInsertRatio(1.0, 10, (-10_000.0, 10_000.0))
    server = rs.ReplayServer(
        "uer", capacity=4_000, obs_shape=OBS_SHAPE, seed=1, sequences=True, rate_limiter=limiter, num_cpus=0
    )
    write_streams(server)
    with server.sequences(8, length=10, prefetch=0) as stream:
        valid = sum(int(stream.sample().mask.sum()) for _ in range(6))
        assert stream.transitions_received == valid
    assert valid < 6 * 80  # episodes of 3 to 29 steps end some sequences early
    assert server.stats()["samples"] == valid
    # 480 inserts at 0.25 samples each: inserts * 0.25 - samples = 120 must stay >= 20, so a
    # request may replay at most 100 transitions.
    tight = rs.SampleToInsertRatio(0.25, 80, (20.0, 220.0))
    held = rs.ReplayServer(
        "uer", capacity=4_000, obs_shape=OBS_SHAPE, seed=1, sequences=True, rate_limiter=tight, num_cpus=0
    )
    write_streams(held)
    # 4 * 30 = 120 steps may be replayed: refused, though its 4 rows (the least it counts) would fit
    with pytest.raises(rs.RateLimiterTimeout, match="sample: waited 0.5 s for the rate limiter"):
        held.sample_sequences(4, 30, timeout=0.5)
    assert held.sample_sequences(4, 25).mask.sum() <= 100  # 4 * 25 = 100 fits
    with pytest.raises(
        ValueError,
        match=r"^batch_size, length: expected at most half the rate limiter's range \(100\), so that inserts and "
        r"samples cannot block each other, got batch_size \* \(burn_in \+ length\) = 4 \* 30 = 120$",
    ):
        held.sequences(4, length=30)


def test_sequence_priority_updates_ride_on_the_next_request_and_change_its_draw():
    server = rs.ReplayServer("per", capacity=4_000, obs_shape=OBS_SHAPE, seed=3, sequences=True, num_cpus=0)
    write_streams(server)
    with server.sequences(16, length=6, prefetch=0) as stream:
        seq = stream.sample()
        target = int(seq.start[0])
        td = np.zeros((16, 6))
        td[seq.start == target] = 1000.0  # every other sampled start at eps
        others = np.setdiff1d(np.arange(*server.live_range()), seq.start)
        server.update_priorities(others, np.zeros(len(others)))  # and every start never sampled
        stream.update_sequence_priorities(seq.start, td, mask=seq.mask)
        after = stream.sample()  # its request carried the update, applied before the draw
    # P(target) >= 1000^a / (1000^a + 480 eps^a) > 0.998 for PER's alpha 0.6, eps 1e-6
    assert (after.start == target).sum() >= 15
    stats = server.stats()
    assert stats["riding_priority_updates"] == 1
    assert stats["priority_update_calls"] == 1  # server.update_priorities' own call, not the stream's
    with server.sequences(4, length=6, prefetch=0) as stream:
        stream.sample()
        stream.update_sequence_priorities(np.array([target]), np.full((1, 6), np.nan))
        with pytest.raises(ValueError, match="td_error"):  # the buffer's own error, at the next request
            stream.sample()


def test_dict_observations_come_back_as_dicts_of_sequences():
    spec = {"position": ((8,), np.uint8), "speed": ((2,), np.float32)}
    server = rs.ReplayServer("uer", capacity=1_000, obs_spec=spec, seed=4, sequences=True, num_cpus=0)
    t = np.arange(60)
    obs = {"position": encode(0, 0, t), "speed": np.stack([t, -t], axis=1).astype(np.float32)}
    next_obs = {"position": encode(0, 0, t + 1), "speed": np.stack([t + 1, -t - 1], axis=1).astype(np.float32)}
    with server.writer(chunk_size=16) as writer:
        writer.add_batch(obs, t % 3, t.astype(np.float64), next_obs, t % 20 == 19)
    seq = server.sample_sequences(8, 10)
    assert set(seq.obs) == set(spec) and seq.obs["speed"].shape == (8, 10, 2)
    for b in range(8):
        steps = int(seq.start[b]) + np.arange(int(seq.mask[b].sum()))
        assert (steps // 20 == steps[0] // 20).all()  # inside one episode
        np.testing.assert_array_equal(seq.obs["position"][b, : len(steps)], encode(0, 0, steps))
        np.testing.assert_array_equal(seq.next_obs["speed"][b, : len(steps), 0], steps + 1)
    torch = pytest.importorskip("torch")
    with server.sequences(4, length=5, device="cpu") as stream:  # dicts of tensors, as sample_sequences(device=)
        tensors = stream.sample()
    assert isinstance(tensors.obs["speed"], torch.Tensor) and tensors.obs["speed"].shape == (4, 5, 2)
    assert isinstance(tensors.mask, torch.Tensor)


def test_bad_sequence_requests_are_refused_in_the_buffers_words():
    with pytest.raises(
        ValueError,
        match=r"^sequences: 'ter' samples none \(sequences are not defined for 'topological' \(TER\): .*another buffer$",
    ):
        rs.ReplayServer("ter", capacity=100, obs_shape=OBS_SHAPE, seed=0, sequences=True, num_cpus=0)
    # An n-step server samples sequences without the option; TER's refusal is the buffer's.
    ter = rs.ReplayServer("ter", capacity=100, obs_shape=OBS_SHAPE, seed=0, n_step=3, num_cpus=0)
    message = (
        "sampler: sequences are not defined for 'topological' (TER): its backward sweep orders single transitions "
        "from terminal states, not sequence starts; use another sampler"
    )
    with pytest.raises(ValueError) as raised:  # at once: the server is empty, nothing was drawn
        ter.sequences(4, length=8)
    assert str(raised.value) == message
    with pytest.raises(ValueError) as raised:
        ter.sample_sequences(4, 8)
    assert str(raised.value) == message
    uer = rs.ReplayServer("uer", capacity=100, obs_shape=OBS_SHAPE, seed=0, sequences=True, num_cpus=0)
    with pytest.raises(
        ValueError, match=r"^length: expected burn_in \+ length <= capacity \(100\), got burn_in=1, length=100$"
    ):
        uer.sequences(4, length=100, burn_in=1)
    with pytest.raises(TypeError, match="length: expected an integer, got float 2.5"):
        uer.sequences(4, length=2.5)
    with pytest.raises(ValueError, match="burn_in: expected an integer >= 0, got -1"):
        uer.sequences(4, length=2, burn_in=-1)
    with pytest.raises(ValueError, match="burn_in: expected its default without a length"):
        uer.sampler(4, burn_in=3)
    with pytest.raises(ValueError, match="pad: expected its default without a length"):
        uer.sampler(4, pad=False)
    with pytest.raises(TypeError, match="pad: expected a bool, got str 'no'"):
        uer.sequences(4, length=2, pad="no")
    plain = rs.ReplayServer("uer", capacity=100, obs_shape=OBS_SHAPE, seed=0, num_cpus=0)
    with pytest.raises(
        ValueError, match=r"length: sequences need whole episodes .* ReplayServer\(\.\.\., sequences=True\)"
    ):
        plain.sequences(4, length=8)
    with pytest.raises(TypeError, match="sequences: expected a bool, got str 'yes'"):
        rs.ReplayServer("uer", capacity=100, obs_shape=OBS_SHAPE, sequences="yes")


def test_extra_per_step_fields_travel_with_the_rows_and_come_back_in_sequences(tmp_path):
    spec = {"recurrent_state": ((2, 3), np.float32), "step": ((), np.float32)}
    server = rs.ReplayServer(
        "uer", capacity=1_000, obs_shape=OBS_SHAPE, extra_spec=spec, seed=6, sequences=True, num_cpus=0
    )
    t = np.arange(90)

    def extra_of(steps):
        state = (steps[:, None, None] * 10 + np.arange(6).reshape(2, 3)).astype(np.float32)
        return {"recurrent_state": state, "step": steps.astype(np.float32)}

    with server.writer(num_envs=1, chunk_size=16) as writer:
        rows = slice(0, 89)
        writer.add_batch(
            encode(0, 0, t[rows]), t[rows] % 3, reward_of(0, 0, t[rows]), encode(0, 0, t[rows] + 1),
            t[rows] % 30 == 29, extra=extra_of(t[rows]),
        )  # fmt: skip
        last = {key: values[0] for key, values in extra_of(t[89:]).items()}
        writer.add(encode(0, 0, 89)[0], 2, 89.0, encode(0, 0, 90)[0], True, extra=last)
        # the buffer's own check, at the writer
        with pytest.raises(
            TypeError, match="extra: expected a dict with the keys 'recurrent_state', 'step', got NoneType"
        ):
            writer.add(encode(0, 0, 90)[0], 0, 0.0, encode(0, 0, 91)[0], False)
    assert len(server) == 90
    seq = server.sample_sequences(8, 12)
    assert set(seq.extra) == set(spec) and seq.extra["recurrent_state"].shape == (8, 12, 2, 3)
    for b in range(8):
        steps = int(seq.start[b]) + np.arange(int(seq.mask[b].sum()))
        expected = extra_of(steps)
        np.testing.assert_array_equal(seq.extra["recurrent_state"][b, : len(steps)], expected["recurrent_state"])
        np.testing.assert_array_equal(seq.extra["step"][b, : len(steps)], expected["step"])
        assert not seq.extra["step"][b, len(steps) :].any()
    batch = server.sample(16)
    np.testing.assert_array_equal(batch.extra["step"], decode(batch.obs)[2])
    server.save(tmp_path)  # its checkpoint holds the extra columns, which a server without them refuses
    plain = rs.ReplayServer("uer", capacity=1_000, obs_shape=OBS_SHAPE, seed=6, sequences=True, num_cpus=0)
    with pytest.raises(ValueError, match="has extra_spec=.*this server None"):
        plain.load(tmp_path)
    plain.close()
    server.load(tmp_path)
    np.testing.assert_array_equal(server.get([5]).extra["step"], [5.0])
