import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Categorical

from pipeline.modules.exploration import EpsilonGreedy, epsilon_at, epsilon_greedy
from pipeline.modules.policies import (
    CARTPOLE_HEURISTICS,
    acrobot_policy,
    cartpole_policy,
    heuristic_policy,
    mountaincar_policy,
    random_policy,
)


def act(policy, obs):
    obs = torch.as_tensor(obs, dtype=torch.float32)
    return policy(TensorDict(observation=obs, batch_size=obs.shape[:-1]))["action"]


@pytest.mark.parametrize("name", list(CARTPOLE_HEURISTICS))
@pytest.mark.parametrize("shape", [(), (6,), (3, 4)])
def test_heuristics_any_batch_shape(name, shape):
    action = act(cartpole_policy(name), torch.randn(*shape, 4))
    assert action.shape == shape and action.dtype == torch.int64
    assert set(action.flatten().tolist()) <= {0, 1}


def test_heuristics_on_hand_made_observations():
    lean_right = [0.0, 0.0, 0.05, 0.0]
    lean_right_falling_left = [0.0, 0.0, 0.05, -0.2]  # 0.05 - 0.1 < 0
    assert act(cartpole_policy("angle"), [lean_right, lean_right_falling_left]).tolist() == [1, 1]
    assert act(cartpole_policy("angle_velocity"), [lean_right, lean_right_falling_left]).tolist() == [1, 0]
    # the cart-velocity heuristic also reacts to the cart moving right
    moving = [0.0, 0.3, -0.01, 0.0]
    assert act(cartpole_policy("angle_velocity"), moving).item() == 0
    assert act(cartpole_policy("cart_velocity"), moving).item() == 1
    # full state: the cart far right shifts the decision
    assert act(cartpole_policy("full_state"), [1.0, 0.0, -0.05, 0.0]).item() == 1


def test_mountaincar_and_acrobot_heuristics():
    assert act(mountaincar_policy(), [[-0.5, 0.01], [-0.5, -0.01]]).tolist() == [2, 0]
    obs = torch.zeros(2, 6)
    obs[0, 5], obs[1, 5] = 1.0, -1.0
    assert act(acrobot_policy(), obs).tolist() == [2, 0]
    assert act(heuristic_policy("MountainCar-v0", "velocity"), [[0.0, 1.0]]).tolist() == [2]
    with pytest.raises(ValueError, match="no heuristic"):
        heuristic_policy("MountainCar-v0", "angle")
    with pytest.raises(ValueError, match="unknown CartPole heuristic"):
        cartpole_policy("nope")


def test_random_policy_seeded_and_uniform():
    obs = torch.zeros(10000, 4)
    a1, a2 = act(random_policy(3, seed=1), obs), act(random_policy(3, seed=1), obs)
    assert torch.equal(a1, a2)
    assert not torch.equal(a1, act(random_policy(3, seed=2), obs))
    counts = torch.bincount(a1, minlength=3).float() / 10000
    assert torch.allclose(counts, torch.full((3,), 1 / 3), atol=0.02)


@pytest.mark.parametrize("eps", [0.05, 0.2, 0.5])
def test_epsilon_greedy_rate_within_binomial_tolerance(eps):
    torch.manual_seed(0)
    n = 40000
    explorer = epsilon_greedy(cartpole_policy("angle"), Categorical(2), eps)
    flips = (act(explorer, torch.tensor([0.0, 0.0, 1.0, 0.0]).expand(n, 4)) == 0).float().mean().item()
    expected = eps / 2  # a random action equals the greedy one half of the time
    assert abs(flips - expected) < 4 * math.sqrt(expected * (1 - expected) / n)


def test_epsilon_greedy_shapes_and_zero():
    explorer = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.0)
    obs = torch.randn(3, 5, 4)
    assert torch.equal(act(explorer, obs), act(cartpole_policy("angle_velocity"), obs))


def test_schedules():
    assert epsilon_at(10, "constant", 0.3, 0.3, 100) == 0.3
    assert epsilon_at(50, "linear", 1.0, 0.1, 100) == pytest.approx(0.55)
    assert epsilon_at(500, "linear", 1.0, 0.1, 100) == pytest.approx(0.1)
    assert epsilon_at(2, "exponential", 1.0, 0.1, 0.5) == pytest.approx(0.25)
    assert epsilon_at(20, "exponential", 1.0, 0.1, 0.5) == pytest.approx(0.1)
    module = EpsilonGreedy(Categorical(2), 1.0, 0.1, schedule="linear", decay=10)
    module.step(5)
    assert float(module.eps) == pytest.approx(0.55)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(eps_init=1.5), r"epsilon must be in \[0, 1\], got 1.5"),
        (dict(eps_init=0.5, eps_end=0.9), "eps_end"),
        (dict(eps_init=0.5, schedule="cosine"), "schedule"),
        (dict(eps_init=0.5, eps_end=0.1, schedule="exponential", decay=1.5), "factor"),
    ],
)
def test_bad_epsilon_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EpsilonGreedy(Categorical(2), **kwargs)
