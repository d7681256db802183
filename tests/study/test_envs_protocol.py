"""The environment protocol of replaycore.study.envs: shapes, dtypes, actions, rewards, time limits."""

import numpy as np
import pytest

from replaycore.study.envs import ENV_NAMES, make_env
from replaycore.study.envs.umaze import UMazeEnv

MINIGRID = ("simple-crossing", "lava-easy", "lava-hard")
MINATAR = {"freeway": 7, "breakout": 4, "asterix": 4, "space-invaders": 6, "seaquest": 10}
MINATAR_ACTIONS = {"freeway": 3, "breakout": 3, "asterix": 5, "space-invaders": 4, "seaquest": 6}


def test_env_names_are_the_documented_ones():
    assert ENV_NAMES == ("umaze", "tmaze", *MINIGRID, *MINATAR)


@pytest.mark.parametrize("name", MINIGRID)
def test_minigrid_image_protocol(name):
    env = make_env(name, seed=3)
    obs, _ = env.reset()
    assert obs.shape == (40, 40, 3) and obs.dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert env.action_space.n == 3
    assert env.unwrapped.max_steps == 4 * 9**2 == 324


@pytest.mark.parametrize("name", MINIGRID)
def test_minigrid_symbolic_protocol(name):
    env = make_env(name, seed=3, observation="symbolic")
    obs, _ = env.reset()
    assert obs.shape == (9, 9, 3) and obs.dtype == np.uint8


def test_minigrid_turning_in_place_costs_one_and_times_out_at_324():
    env = make_env("simple-crossing", seed=0)
    env.reset()
    for step in range(1, 325):
        _, reward, terminated, truncated, _ = env.step(0)  # turn left forever
        assert reward == -1.0 and not terminated
        assert truncated == (step == 324)


def _walk_to(env, target_type):
    """Drives the agent with a BFS over (position, direction) until it steps on target_type."""
    from collections import deque

    base = env.unwrapped
    start = (tuple(base.agent_pos), base.agent_dir)
    dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)]  # minigrid: 0 right, 1 down, 2 left, 3 up
    parent = {start: None}
    queue = deque([start])
    goal_state = None
    while queue:
        (pos, d) = state = queue.popleft()
        for action in range(3):
            if action == 0:
                nxt = (pos, (d - 1) % 4)
            elif action == 1:
                nxt = (pos, (d + 1) % 4)
            else:
                fwd = (pos[0] + dirs[d][0], pos[1] + dirs[d][1])
                cell = base.grid.get(*fwd)
                if cell is not None and cell.type == target_type:
                    goal_state = (state, action)
                    queue.clear()
                    break
                if cell is not None and not cell.can_overlap():
                    continue
                if cell is not None and cell.type == "lava":
                    continue
                nxt = (fwd, d)
            if nxt not in parent:
                parent[nxt] = (state, action)
                queue.append(nxt)
    assert goal_state is not None
    actions = [goal_state[1]]
    state = goal_state[0]
    while parent[state] is not None:
        state, action = parent[state]
        actions.append(action)
    return actions[::-1]


@pytest.mark.parametrize("target, expected", [("goal", 324.0), ("lava", -324.0)])
def test_lava_crossing_terminal_rewards(target, expected):
    env = make_env("lava-easy", seed=5)
    env.reset()
    actions = _walk_to(env, target)
    for action in actions[:-1]:
        _, reward, terminated, truncated, _ = env.step(action)
        assert (reward, terminated, truncated) == (-1.0, False, False)
    _, reward, terminated, truncated, _ = env.step(actions[-1])
    assert reward == expected and terminated and not truncated


def test_minigrid_layouts_change_unless_fixed():
    def first_obs(env, episodes=3):
        return [env.reset()[0] for _ in range(episodes)]

    varying = first_obs(make_env("lava-easy", seed=1))
    assert not np.array_equal(varying[0], varying[1]) or not np.array_equal(varying[1], varying[2])
    fixed = first_obs(make_env("lava-easy", seed=1, fixed_layout=True))
    assert all(np.array_equal(fixed[0], obs) for obs in fixed)


def test_seeded_envs_repeat_their_episodes():
    a, b = make_env("lava-hard", seed=7), make_env("lava-hard", seed=7)
    for _ in range(2):
        assert np.array_equal(a.reset()[0], b.reset()[0])


@pytest.mark.parametrize("name", list(MINATAR))
def test_minatar_protocol(name):
    env = make_env(name, seed=0)
    obs, _ = env.reset()
    assert obs.shape == (10, 10, MINATAR[name]) and obs.dtype == np.uint8
    assert set(np.unique(obs)) <= {0, 1}
    assert env.action_space.n == MINATAR_ACTIONS[name]
    assert env.unwrapped.game.sticky_action_prob == pytest.approx(0.1)
    assert make_env(name, sticky_actions=0.0).unwrapped.game.sticky_action_prob == 0.0
    # full_action_set: the game's v0, with all 6 actions (the MinAtar paper's setting).
    full = make_env(name, seed=0, full_action_set=True)
    assert full.action_space.n == 6 and full.unwrapped.spec.id.endswith("-v0")
    assert full.reset()[0].shape == (10, 10, MINATAR[name])


def test_full_gymnasium_ids_work():
    env = make_env("MiniGrid-LavaCrossingS9N1-v0", seed=0)
    assert env.reset()[0].shape == (40, 40, 3)
    assert make_env("MinAtar/Breakout-v1").action_space.n == 3


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="observation"):
        make_env("umaze", observation="pixels")
    with pytest.raises(ValueError, match="sticky_actions"):
        make_env("lava-easy", sticky_actions=0.1)
    with pytest.raises(ValueError, match="fixed_layout"):
        make_env("breakout", fixed_layout=True)
    with pytest.raises(ValueError, match="full_action_set: only MinAtar and Atari"):
        make_env("lava-easy", full_action_set=True)
    with pytest.raises(TypeError, match="name"):
        make_env(3)


def test_umaze_protocol_and_shortest_path():
    env = make_env("umaze", seed=0)
    obs, _ = env.reset()
    assert obs.shape == (40, 40, 3) and obs.dtype == np.uint8 and env.action_space.n == 4
    # Shortest route: left 4, down 6, right 4, up 2 (the last step reaches the goal).
    path = [2] * 4 + [1] * 6 + [3] * 4 + [0] * 2
    for action in path[:-1]:
        _, reward, terminated, truncated, _ = env.step(action)
        assert (reward, terminated, truncated) == (-1.0, False, False)
    _, reward, terminated, _, _ = env.step(path[-1])
    assert terminated and reward == env.unwrapped.max_steps == 100


def test_umaze_times_out_with_truncation():
    env = UMazeEnv(observation="symbolic", max_steps=10)
    env.reset()
    flags = [env.step(0)[2:4] for _ in range(10)]  # bump into the top wall
    assert flags == [(False, False)] * 9 + [(False, True)]


def test_umaze_random_exploration_is_skewed():
    """Figure 4.1b / 4.2: random exploration rarely enters the U.

    Measure: over 20,000 random steps (seed 0), the 15 floor cells inside the U (rows 4-6,
    columns 3-7, under the U's roof) get less than a quarter of the share they would get if every floor
    cell were visited equally, and the most visited fifth of the cells hold over 40% of the
    visits (uniform visits: 20%).
    """
    env = UMazeEnv(observation="symbolic")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    visits = np.zeros(env.grid.shape, dtype=np.int64)
    for _ in range(20_000):
        visits[env.agent] += 1
        _, _, terminated, truncated, _ = env.step(int(rng.integers(4)))
        if terminated or truncated:
            env.reset()
    floor = env.grid != 1
    inside = np.zeros_like(floor)
    inside[4:7, 3:8] = True
    inside &= floor
    inside_share = visits[inside].sum() / visits.sum()
    uniform_share = inside.sum() / floor.sum()
    assert inside_share < uniform_share / 4
    sorted_visits = np.sort(visits[floor])[::-1]
    assert sorted_visits[: floor.sum() // 5].sum() / visits.sum() > 0.40


# -- the "planes" observation (the cpu protocol's) ---------------------------------------------
@pytest.mark.parametrize("name", MINIGRID)
def test_minigrid_planes_are_one_hot_objects_and_agent_direction(name):
    from replaycore.study.envs.minigrid_protocol import PLANE_CHANNELS

    env = make_env(name, seed=5, observation="planes")
    obs, _ = env.reset()
    base = env.unwrapped
    assert obs.shape == (9, 9, len(PLANE_CHANNELS)) == (9, 9, 7) and obs.dtype == np.uint8
    rng = np.random.default_rng(0)
    for _ in range(200):
        assert env.observation_space.contains(obs)
        codes = base.grid.encode()[:, :, 0]  # minigrid's object codes: wall 2, goal 8, lava 9
        for channel, code in enumerate((2, 9, 8)):
            np.testing.assert_array_equal(obs[:, :, channel], codes == code)
        agent = obs[:, :, 3:]
        assert agent.sum() == 1  # exactly one (position, direction) lit
        x, y = base.agent_pos
        assert agent[x, y, base.agent_dir] == 1
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(3)))
        if terminated or truncated:
            obs, _ = env.reset()


def test_skipping_the_partial_view_leaves_the_dynamics_unchanged():
    """The same seed and actions give the same full-state observations and rewards as a plain
    minigrid env (which computes the partial view) wrapped the same way."""
    import gymnasium as gym
    from minigrid.wrappers import FullyObsWrapper

    env = make_env("lava-hard", seed=11, observation="symbolic")
    plain = FullyObsWrapper(gym.make("MiniGrid-LavaCrossingS9N2-v0"))
    obs, _ = env.reset()
    reference, _ = plain.reset(seed=11)
    rng = np.random.default_rng(1)
    for _ in range(500):
        np.testing.assert_array_equal(obs, reference["image"])
        action = int(rng.integers(3))
        obs, reward, terminated, truncated, _ = env.step(action)
        reference, plain_reward, plain_terminated, plain_truncated, _ = plain.step(action)
        assert (terminated, truncated) == (plain_terminated, plain_truncated)
        assert (reward > 0) == (plain_reward > 0)
        if terminated or truncated:
            obs, _ = env.reset()
            reference, _ = plain.reset()


def test_planes_refuse_objects_they_have_no_channel_for():
    from replaycore.study.envs.minigrid_protocol import ObjectPlanes

    import gymnasium as gym
    import minigrid  # noqa: F401

    env = ObjectPlanes(gym.make("MiniGrid-DoorKey-5x5-v0"))
    with pytest.raises(ValueError, match="'door'|'key'"):
        env.reset(seed=0)


def test_umaze_planes():
    env = UMazeEnv(observation="planes")
    obs, _ = env.reset()
    assert obs.shape == (9, 11, 3) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(obs[:, :, 0], env.grid == 1)  # walls
    assert obs[:, :, 1].sum() == 1 and obs[:, :, 2].sum() == 1 and obs[env.start + (2,)] == 1


def test_unknown_observation_names_the_choices():
    with pytest.raises(ValueError, match="'image', 'symbolic', 'planes'"):
        make_env("lava-easy", observation="rgb")


def test_tmaze_shows_its_cue_only_at_the_first_cell_and_rewards_the_cued_arm():
    from replaycore.study.envs.tmaze import NORTH, SOUTH

    cues = set()
    for seed in range(8):
        env = make_env("tmaze", seed=seed, observation="partial")
        obs, info = env.reset()
        assert obs.dtype == np.uint8 and env.observation_space.contains(obs) and env.action_space.n == 2
        cue = NORTH if obs[0] else SOUTH
        cues.add(cue)
        assert info["cue"] == ("north", "south")[cue] and obs.sum() == 1 and obs[:2].any()
        length = env.unwrapped.length
        for cell in range(1, length + 1):
            # Either action walks the corridor; the corridor and the junction look the same whatever the cue.
            obs, reward, terminated, truncated, _ = env.step(cell % 2)
            assert obs.tolist() == ([0, 0, 0, 1] if cell == length else [0, 0, 1, 0])
            assert reward == 0.0 and not (terminated or truncated)
        answer = cue if seed % 2 == 0 else 1 - cue
        _, reward, terminated, truncated, _ = env.step(answer)
        assert terminated and not truncated and reward == (1.0 if answer == cue else 0.0)
    assert cues == {NORTH, SOUTH}


def test_tmaze_takes_only_the_partial_view():
    with pytest.raises(ValueError, match="the T-maze's one observation is 'partial'"):
        make_env("tmaze")


@pytest.mark.parametrize("target", ["goal", "lava", "time limit"])
def test_an_episode_reached_the_goal_exactly_when_its_return_is_positive(target):
    from replaycore.study.envs.minigrid_protocol import reached_goal

    env = make_env("lava-easy", seed=5)
    env.reset()
    actions = [] if target == "time limit" else _walk_to(env, target)
    # As late as the time limit allows: whole turns in place (4 lefts) before the path.
    delay = 4 * ((324 - len(actions)) // 4) if target == "goal" else 0
    episode_return, ended = 0.0, False
    for action in [0] * delay + actions + [0] * 324:
        _, reward, terminated, truncated, _ = env.step(action)
        episode_return += reward
        if terminated or truncated:
            ended = True
            break
    assert ended and reached_goal(episode_return) == (target == "goal")
    if target == "goal":
        assert 0 < episode_return <= 4  # the latest goal still leaves a positive return
