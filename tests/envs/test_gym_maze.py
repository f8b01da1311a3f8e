"""The gymnasium Maze / QMaze (pipeline.envs.maze.gymnasium_env): API, seeding, dynamics equal to the TorchRL env."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import pipeline  # noqa: F401  (registers pipeline/QMaze-v0 and pipeline/Maze-v0)
from pipeline.envs.maze import MazeEnv, MazeModel
from pipeline.envs.maze.gymnasium_env import MAZE_ID, QMAZE_ID, GymMaze, GymQMaze, register_envs
from pipeline.envs.maze.layout import WALL, prim_maze
from pipeline.run.errors import ConfigError

IDS = [QMAZE_ID, MAZE_ID]


def test_import_registers_both_ids_idempotently():
    for env_id, cls in ((QMAZE_ID, GymQMaze), (MAZE_ID, GymMaze)):
        assert env_id in gymnasium.registry
        assert gymnasium.registry[env_id].entry_point == f"pipeline.envs.maze.gymnasium_env:{cls.__name__}"
    spec = gymnasium.registry[QMAZE_ID]
    register_envs()  # a second call must neither raise nor replace the registration
    assert gymnasium.registry[QMAZE_ID] is spec


@pytest.mark.parametrize("env_id", IDS)
def test_passes_gymnasium_env_checker(env_id):
    env = gymnasium.make(env_id, size=15)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    assert env.action_space == gymnasium.spaces.Discrete(4)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["entrance"] in env.unwrapped.entrances


def test_spaces_and_defaults():
    q = gymnasium.make(QMAZE_ID, size=15).unwrapped
    assert isinstance(q, GymQMaze) and q.move_prob == 0.6 and q.max_steps == 10 * 15**2 and q.maze_seed == 0
    assert q.observation_space == gymnasium.spaces.Discrete(15 * 15)
    m = gymnasium.make(MAZE_ID, size=9, maze_seed=3).unwrapped
    assert isinstance(m, GymMaze) and m.move_prob == 1.0 and m.max_steps == 10 * 81
    assert np.array_equal(m.layout, prim_maze(9, seed=3).numpy())
    assert set(m.observation_space.spaces) == {"dist_to_exit", "neighbours"}
    assert m.observation_space["dist_to_exit"].shape == (2,) and m.observation_space["neighbours"].shape == (3, 3)


@pytest.mark.parametrize(
    "kwargs, rule",
    [
        (dict(move_prob=1.5), r"move_prob .* must be in \[0, 1\], got 1.5"),
        (dict(slip=-0.1), r"must be in \[0, 1\], got -0.1"),
        (dict(max_steps=0), "max_steps must be an integer >= 1"),
        (dict(size=4), "size"),
        (dict(render_mode="human"), "render_mode must be None or one of"),
    ],
)
def test_bad_arguments_raise(kwargs, rule):
    with pytest.raises(ConfigError, match=rule):
        GymQMaze(**{"size": 7, **kwargs})


def test_invalid_action_raises():
    env = GymQMaze(size=7)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="4"):
        env.step(4)


def as_key(obs):
    """A comparable form of an observation (a Dict observation holds arrays)."""
    return tuple(tuple(v.ravel().tolist()) for _, v in sorted(obs.items())) if isinstance(obs, dict) else obs


def rollout(env, seed, steps=300):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trajectory = [as_key(obs)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trajectory.append((as_key(obs), reward, terminated, truncated, info["move"]))
        if terminated or truncated:
            obs, _ = env.reset()
            trajectory.append(as_key(obs))
    return trajectory


def test_same_seed_same_trajectory():
    a = rollout(gymnasium.make(QMAZE_ID, size=15).unwrapped, seed=7)
    b = rollout(gymnasium.make(QMAZE_ID, size=15).unwrapped, seed=7)
    c = rollout(gymnasium.make(QMAZE_ID, size=15).unwrapped, seed=8)
    assert a == b
    assert a != c


def test_maze_same_seed_same_trajectory():
    a = rollout(GymMaze(size=15, slip=0.8), seed=3, steps=200)
    b = rollout(GymMaze(size=15, slip=0.8), seed=3, steps=200)
    c = rollout(GymMaze(size=15, slip=0.8), seed=4, steps=200)
    assert a == b
    assert a != c


def test_reset_draws_every_entrance():
    env = GymQMaze(size=15)
    seen = [env.reset(seed=s)[0] for s in range(200)]
    assert set(seen) == set(MazeModel(prim_maze(15, 0)).entrances.tolist())


@pytest.mark.parametrize("size,maze_seed", [(15, 0), (8, 2)])
def test_deterministic_dynamics_equal_maze_model(size, maze_seed):
    """Every free cell, move and entrance: gym's step == MazeModel's table (TorchRL env's dynamics)."""
    model = MazeModel(prim_maze(size, seed=maze_seed))
    env = GymQMaze(size=size, move_prob=1.0, maze_seed=maze_seed)
    env.reset(seed=0)
    assert env.entrances.tolist() == model.entrances.tolist() and env.exit_state == model.exit_state
    free = model.free.nonzero().flatten().tolist()
    checked = 0
    for entrance in model.entrances.tolist():
        rewards = model.rewards_for_entrance(torch.tensor(entrance))
        env.entrance = entrance
        for s in free:
            for m in range(4):
                env.state, env.steps = s, 0
                obs, reward, terminated, truncated, info = env.step(m)
                assert obs == int(model.next_state[s, m]), (s, m)
                assert reward == float(rewards[s, m]), (s, m, entrance)
                assert terminated == bool(model.terminal[s, m]) and not truncated
                assert info == {"move": m, "slipped": False}
                checked += 1
    assert checked == len(free) * 4 * len(model.entrances)


def test_maze_observations_equal_torchrl_maze_env():
    layout = prim_maze(15, seed=0)
    torch_env = MazeEnv(layout, seed=0)
    env = GymMaze(size=15)
    for entrance in torch_env.model.entrances.tolist()[:3]:
        env.entrance = entrance
        torch_env._entrance = torch.tensor([entrance])
        for s in torch_env.model.free.nonzero().flatten().tolist():
            env.state = s
            torch_env._pos = torch.tensor([s])
            expected = torch_env._observe()
            obs = env._observe()
            assert env.observation_space.contains(obs)
            assert obs["dist_to_exit"].tolist() == expected["dist_to_exit"].tolist()
            assert obs["neighbours"].tolist() == expected["neighbours"].tolist(), s


def test_slip_frequencies():
    """~20,000 steps from one cell: the intended move with 0.6, each other move with 0.4/3."""
    env = GymQMaze(size=15, move_prob=0.6)
    env.reset(seed=123)
    start, n, action = env.entrance, 20_000, 3  # RIGHT
    counts = np.zeros(4, dtype=int)
    for _ in range(n):
        env.state, env.steps = start, 0
        obs, reward, *_, info = env.step(action)
        counts[info["move"]] += 1
        assert info["slipped"] == (info["move"] != action)
        assert obs == env.next_state[start, info["move"]]  # the move reported is the move made
    for m in range(4):
        p = 0.6 if m == action else 0.4 / 3
        sd = math.sqrt(n * p * (1 - p))
        assert abs(counts[m] - n * p) < 4 * sd, (m, counts)


def test_truncation_after_max_steps():
    env = gymnasium.make(QMAZE_ID, size=7, slip=1.0, max_steps=5)
    assert env.spec.max_episode_steps is None  # the env truncates itself
    obs, _ = env.reset(seed=0)
    up = 0  # from the second row, UP always hits the bounding wall: no movement, no termination
    flags = [env.step(up)[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    env.reset()
    assert env.step(up)[3] is False  # reset clears the count


def test_reaching_the_exit_terminates_with_size_squared():
    env = GymQMaze(size=7, slip=1.0)
    env.reset(seed=0)
    model = MazeModel(prim_maze(7, 0))
    into_exit = (model.next_state == model.exit_state) & ~model.hits_wall
    s, m = (int(x) for x in into_exit.nonzero()[0])
    env.state = s
    obs, reward, terminated, truncated, _ = env.step(m)
    assert (obs, reward, terminated, truncated) == (model.exit_state, 49.0, True, False)


def test_render_ansi(capsys):
    env = gymnasium.make(MAZE_ID, size=15, render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert capsys.readouterr().out == ""  # returned, never printed
    assert isinstance(text, str)
    rows = text.split("\n")
    assert len(rows) == 15 and all(len(r) == 15 for r in rows)
    assert text.count("A") == 1 and text.count("O") == 1 and set(text) <= set("#.IOA\n")
    layout = prim_maze(15, 0).numpy()
    assert [[ch == "#" for ch in r] for r in rows] == (layout == WALL).tolist()
    u = env.unwrapped
    assert rows[u.state // 15][u.state % 15] == "A"
    env.step(1)
    assert env.render().count("A") == 1


def test_render_rgb_array_and_none():
    env = gymnasium.make(QMAZE_ID, size=7, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert isinstance(image, np.ndarray) and image.dtype == np.uint8
    assert image.ndim == 3 and image.shape[2] == 3 and image.shape[0] > 50 and image.shape[1] > 50
    assert image.min() < 100 and image.max() > 200  # walls dark, floor light: a drawn maze
    import matplotlib.pyplot as plt

    assert plt.get_fignums() == []  # no figure left open
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert GymQMaze(size=7).render() is None


def test_sb3_ppo_trains_and_predicts():
    sb3 = pytest.importorskip("stable_baselines3")
    torch.manual_seed(0)
    env = gymnasium.make(QMAZE_ID, size=7)
    model = sb3.PPO(
        "MlpPolicy",
        env,
        n_steps=256,
        batch_size=64,
        n_epochs=4,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=[32]),
        verbose=0,
    )
    model.learn(total_timesteps=3_000)
    assert model.num_timesteps >= 3_000
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
    obs, reward, *_ = env.step(int(action))
    assert env.observation_space.contains(obs) and np.isfinite(reward)


def test_sb3_dqn_runs_on_dict_observation_maze():
    sb3 = pytest.importorskip("stable_baselines3")
    env = gymnasium.make(MAZE_ID, size=7)
    model = sb3.DQN(
        "MultiInputPolicy",
        env,
        buffer_size=2_000,
        learning_starts=100,
        seed=0,
        device="cpu",
        policy_kwargs=dict(net_arch=[32]),
        verbose=0,
    )
    model.learn(total_timesteps=500)
    assert model.num_timesteps >= 500
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
