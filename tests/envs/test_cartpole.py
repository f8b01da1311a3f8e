import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from pipeline.envs import CartPoleEnv, make_env
from pipeline.envs.cartpole import cartpole_step


@pytest.mark.parametrize("num_envs", [1, 5])
def test_specs_and_shapes(num_envs):
    env = CartPoleEnv(num_envs, seed=0)
    check_env_specs(env)
    batch = () if num_envs == 1 else (num_envs,)
    td = env.rollout(7, break_when_any_done=False)
    assert td.shape == (*batch, 7)
    assert td["observation"].dtype == torch.float32
    assert td["next", "reward"].shape == (*batch, 7, 1)


def test_step_equals_gymnasium_from_same_states_and_actions():
    gen = np.random.default_rng(0)
    states = gen.uniform([-2.3, -2, -0.2, -2.5], [2.3, 2, 0.2, 2.5], size=(300, 4))
    actions = gen.integers(0, 2, size=300)
    ref = gym.make("CartPole-v1").unwrapped
    ref.reset(seed=0)
    expected, expected_term = [], []
    for s, a in zip(states, actions):
        ref.state = s.copy()
        obs, _, term, _, _ = ref.step(int(a))
        expected.append(ref.state.copy())
        expected_term.append(term)
    nxt, term = cartpole_step(torch.as_tensor(states), torch.as_tensor(actions))
    np.testing.assert_allclose(nxt.numpy(), np.array(expected), rtol=0, atol=1e-12)
    assert term.tolist() == expected_term


def test_trajectories_equal_gymnasium_step_by_step():
    """Whole episodes through the env's own step, from gymnasium's seeded starts."""
    env = make_env("CartPole-v1", backend="torch")
    ref = gym.make("CartPole-v1")
    gen = np.random.default_rng(1)
    for episode in range(5):
        ref.reset(seed=100 + episode)
        obs_ref, _ = ref.reset()
        env.set_seed(100 + episode)
        td = env.reset()
        assert torch.equal(td["observation"], torch.as_tensor(obs_ref))
        for _ in range(500):
            a = int(gen.integers(0, 2))
            obs_ref, r, term, trunc, _ = ref.step(a)
            td = env.step(td.set("action", torch.tensor(a)))
            nxt = td["next"]
            np.testing.assert_allclose(nxt["observation"].numpy(), obs_ref, rtol=0, atol=1e-6)
            assert bool(nxt["terminated"]) == term and float(nxt["reward"]) == r
            if term or trunc:
                break
            td = td["next"]


def test_seeded_resets_equal_gymnasium_vector_env():
    env = make_env("CartPole-v1", num_envs=6, seed=42, backend="torch")
    ref = make_env("CartPole-v1", num_envs=6, seed=42, backend="gym")
    assert torch.equal(env.reset()["observation"], ref.reset()["observation"])
    # and the lecture's gymnasium: sub-env i is reset(seed=42 + i), then reset() again
    plain = gym.make("CartPole-v1")
    plain.reset(seed=42 + 4)
    second, _ = plain.reset()
    env.set_seed(42)
    assert torch.equal(env.reset()["observation"][4], torch.as_tensor(second))


@pytest.mark.parametrize("env_id,limit", [("CartPole-v0", 200), ("CartPole-v1", 500)])
def test_time_limits(env_id, limit):
    from pipeline.modules.policies import cartpole_policy

    env = make_env(env_id, num_envs=3, seed=0, backend="torch")
    td = env.rollout(limit + 50, cartpole_policy("angle_velocity"), break_when_any_done=True)
    assert td.shape[-1] == limit
    assert td["next", "truncated"][:, -1].all() and not td["next", "terminated"].any()


def test_termination_thresholds():
    state = torch.tensor([[2.399, 0.0, 0.0, 0.0], [0.0, 0.0, 0.2094, 0.0], [0.0, 0.0, 0.0, 0.0]],
                         dtype=torch.float64)
    state[0, 1] = 1.0  # moves past 2.4
    state[1, 3] = 1.0  # tips past 12 degrees
    _, term = cartpole_step(state, torch.tensor([1, 1, 1]))
    assert term.tolist() == [True, True, False]


def test_same_seed_same_rollout_and_device_aware():
    torch.manual_seed(0)
    r1 = make_env("CartPole-v1", num_envs=4, seed=7).rollout(30, break_when_any_done=False)
    torch.manual_seed(0)
    r2 = make_env("CartPole-v1", num_envs=4, seed=7).rollout(30, break_when_any_done=False)
    assert torch.equal(r1["observation"], r2["observation"])
    assert r1.device == torch.device("cpu")
