"""The recurrent DQN through the training loop: a run's outputs, checkpoints and resume,
the stored recurrent state and the refusals (its learner: test_recurrent_agent.py)."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from _toy_envs import chain_factory

from replaycore import ReplayBuffer
from replaycore.study.dqn import TrainConfig, train
from replaycore.study.dqn.metrics import read_csv
from replaycore.study.dqn.recurrent_network import RecurrentQNetwork
from replaycore.study.dqn.trainer import RunInputError

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TINY = TrainConfig(
    total_steps=1200,
    capacity=1000,
    learning_starts=100,
    batch_size=8,
    train_every=2,
    target_every=100,
    eps_decay_steps=600,
    eval_every=400,
    eval_episodes=2,
    lr=1e-3,
    hidden_size=16,
    network="mlp",
    agent="r2d2",
    sequence_length=6,
    burn_in=3,
    lstm_size=8,
    n_step=3,
)


def read(path):
    return (path / "metrics.csv").read_text(), (path / "episodes.csv").read_text()


@pytest.mark.parametrize("buffer", ["uer", "per", "usr"])
def test_a_recurrent_run_writes_a_dqn_runs_outputs(tmp_path, buffer):
    result = train(chain_factory(), buffer, TINY, out_dir=tmp_path, seed=0, env_name="chain")
    rows = read_csv(tmp_path / "metrics.csv")
    assert result.finished and [int(r["step"]) for r in rows] == [400, 800, 1200]
    assert int(rows[-1]["updates"]) == result.updates == (1200 - 100) // 2 + 1
    info = json.loads((tmp_path / "config.json").read_text())
    assert info["config"]["agent"] == "r2d2" and info["config"]["burn_in"] == 3
    assert (tmp_path / "done.json").exists() and (tmp_path / "model.pt").exists()


@pytest.mark.parametrize("buffer, recurrent_state", [("uer", "stored"), ("per", "stored"), ("usr", "zero")])
def test_a_resumed_recurrent_run_equals_an_uninterrupted_one(tmp_path, buffer, recurrent_state):
    config = TINY.replace(checkpoint_every=500, recurrent_state=recurrent_state)
    train(chain_factory(), buffer, config, out_dir=tmp_path / "whole", seed=1)
    interrupted = train(chain_factory(), buffer, config, out_dir=tmp_path / "parts", seed=1, stop_at_step=700)
    assert not interrupted.finished and interrupted.steps == 700
    resumed = train(chain_factory(), buffer, config, out_dir=tmp_path / "parts", seed=1)
    assert resumed.finished
    assert read(tmp_path / "whole") == read(tmp_path / "parts")


def test_ter_is_refused_in_one_line(tmp_path):
    with pytest.raises(
        RunInputError, match="'ter' samples none \\(sequences are not defined for 'topological'"
    ) as error:
        train(chain_factory(), "ter", TINY, out_dir=tmp_path, seed=0)
    assert "\n" not in str(error.value) and not (tmp_path / "config.json").exists()


def test_the_buffer_stores_the_actors_state_before_each_step(tmp_path):
    # No updates (learning starts after the run), so the actor's network is the initial one
    # throughout: each stored state is that network unrolled from zeros over the episode so far.
    config = TINY.replace(total_steps=300, learning_starts=400, checkpoint_every=250, eval_every=250)
    with pytest.warns(RuntimeWarning, match="no gradient update"):
        train(chain_factory(), "uer", config, out_dir=tmp_path, seed=0, stop_at_step=250)
    state = torch.load(tmp_path / "checkpoint" / "state.pt", weights_only=False)
    buffer = ReplayBuffer.load(tmp_path / "checkpoint" / "buffer.rcb")
    network = RecurrentQNetwork("mlp", (6,), 3, lstm_size=TINY.lstm_size, input_scale=1.0, hidden_size=TINY.hidden_size)
    network.load_state_dict(state["agent"]["online"])
    stored = buffer.get(np.arange(len(buffer)))
    expected, current = [], network.initial_state(1)
    with torch.no_grad():
        for obs, ended in zip(stored.obs, stored.terminated | stored.truncated):
            expected.append(current[0].numpy())
            _, current = network(torch.as_tensor(obs)[None, None], current)
            if ended:
                current = network.initial_state(1)
    np.testing.assert_allclose(stored.extra["recurrent_state"], np.stack(expected), rtol=0, atol=1e-6)
    assert stored.terminated.sum() >= 2 and not stored.extra["recurrent_state"][0].any()


def test_the_partial_view_of_the_memory_task():
    pytest.importorskip("minigrid")
    from replaycore.study.envs import make_env

    env = make_env("MiniGrid-MemoryS7-v0", seed=0, observation="partial")
    obs, _ = env.reset()
    assert obs.shape == (7, 7, 3) and obs.dtype == np.uint8 and env.observation_space.high.max() == 10
    assert env.observation_space.contains(obs) and obs.any()  # the placeholder view would be all zeros
    with pytest.raises(ValueError, match="observation: 'partial' is MiniGrid's"):
        make_env("umaze", observation="partial")


def test_minigrids_native_rewards_replace_the_ter_codes_and_leave_other_configs_unchanged():
    pytest.importorskip("minigrid")
    from replaycore.study.envs import make_env

    assert "minigrid_reward" not in TrainConfig().to_dict()
    assert TrainConfig(minigrid_reward="native").to_dict()["minigrid_reward"] == "native"
    rewards = {}
    for reward in ("ter", "native"):
        env = make_env("MiniGrid-MemoryS7-v0", seed=0, observation="partial", minigrid_reward=reward)
        env.reset()
        rewards[reward] = env.step(0)[1]  # a turn: -1 a step, or minigrid's 0
    assert rewards == {"ter": -1.0, "native": 0.0}
    with pytest.raises(ValueError, match="minigrid_reward: only MiniGrid"):
        make_env("breakout", minigrid_reward="native")


def test_the_minimal_r2d2_example_learns_its_cue_recall_task():
    import runpy

    from paths import ROOT

    main = runpy.run_path(str(ROOT / "examples" / "r2d2_minimal.py"))["main"]
    # Guessing is right half of the time: over 500 episodes a success rate above 0.75 has
    # probability below 1e-28 under guessing (binomial tail), so it means the cue is remembered.
    assert main(["--buffer", "per", "--steps", "6000", "--seed", "0"]) > 0.75


def test_a_dqn_checkpoint_without_a_recurrent_state_resumes(tmp_path):
    # Checkpoints written before the r2d2 agent existed hold no "recurrent_state" entry.
    config = TINY.replace(agent="dqn", checkpoint_every=500)
    train(chain_factory(), "uer", config, out_dir=tmp_path / "whole", seed=2)
    train(chain_factory(), "uer", config, out_dir=tmp_path / "parts", seed=2, stop_at_step=600)
    path = tmp_path / "parts" / "checkpoint" / "state.pt"
    state = torch.load(path, weights_only=False)
    del state["recurrent_state"]
    torch.save(state, path)
    assert train(chain_factory(), "uer", config, out_dir=tmp_path / "parts", seed=2).finished
    assert (tmp_path / "whole" / "metrics.csv").read_text() == (tmp_path / "parts" / "metrics.csv").read_text()
