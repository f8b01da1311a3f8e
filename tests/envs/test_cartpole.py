import gymnasium as gym
import numpy as np
import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs import EnvBase, RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from pipeline.envs import CartPoleEnv, make_env
from pipeline.envs.cartpole import cartpole_step, physics_step
from pipeline.modules.actor_critic import make_actor_critic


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
    for s, a in zip(states, actions, strict=True):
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
    state = torch.tensor([[2.399, 0.0, 0.0, 0.0], [0.0, 0.0, 0.2094, 0.0], [0.0, 0.0, 0.0, 0.0]], dtype=torch.float64)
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


class _GenericPath(CartPoleEnv):
    """The same env stepped by TorchRL's generic ``EnvBase.step_and_maybe_reset`` (step, step_mdp, maybe_reset)."""

    def step_and_maybe_reset(self, tensordict):
        return EnvBase.step_and_maybe_reset(self, tensordict)


class _TorchArrays(CartPoleEnv):
    """The path a GPU takes (the state in torch tensors), run on CPU."""

    def _zeros(self, *shape, dtype):
        self._on_numpy = False
        return super()._zeros(*shape, dtype=dtype)


def _collect(env, num_envs, batches=3):
    torch.manual_seed(0)
    actor, _ = make_actor_critic(make_env("CartPole-v1"), hidden=(8,))
    collector = Collector(
        env,
        actor,
        frames_per_batch=num_envs * 40,
        total_frames=num_envs * 40 * batches,
        device="cpu",
        auto_register_policy_transforms=False,
    )
    data = torch.cat(list(collector), -1)
    collector.shutdown()
    return data


@pytest.mark.parametrize("num_envs", [1, 8])
def test_the_fast_step_equals_torchrl_generic_path_and_the_transform_chain(num_envs):
    """The trusted ``step_and_maybe_reset`` against TorchRL's own path on the same env, and against the env
    without its own limit and counters under TorchRL's ``StepCounter`` and ``RewardSum``: equal batches,
    resets and truncations included."""
    fast = _collect(make_env("CartPole-v1", num_envs=num_envs, seed=3, max_episode_steps=30), num_envs)
    generic = _collect(_GenericPath(num_envs, max_steps=30, seed=3), num_envs)
    chain = TransformedEnv(CartPoleEnv(num_envs, max_steps=None, seed=3), StepCounter(max_steps=30))
    chain.append_transform(RewardSum())
    chained = _collect(chain, num_envs)
    in_torch = _collect(_TorchArrays(num_envs, max_steps=30, seed=3), num_envs)
    assert fast["next", "done"].sum() >= 3 and (num_envs == 1 or fast["next", "truncated"].any())
    assert set(fast.keys(True, True)) == set(generic.keys(True, True)) == set(chained.keys(True, True))
    for key in fast.keys(True, True):
        assert torch.equal(fast[key], generic[key]), key
        assert torch.equal(fast[key], chained[key]), key
        assert torch.equal(fast[key], in_torch[key]), key


def test_numpy_and_torch_physics_agree_to_an_ulp():
    """The numpy physics (CPU) is gymnasium's bit for bit (test above); torch's (other devices) agrees to within
    an ulp: its vectorised sin/cos can differ from libm's in the last bit (3 of these 500 angles on one CPU)."""
    gen = np.random.default_rng(1)
    columns = gen.uniform(-0.3, 0.3, size=(4, 500))
    actions = gen.integers(0, 2, size=500)
    a, ta = physics_step(columns, actions, np)
    b, tb = physics_step(torch.as_tensor(columns), torch.as_tensor(actions), torch)
    np.testing.assert_allclose(b.numpy(), a, rtol=0, atol=4 * np.finfo(np.float64).eps)
    assert not np.array_equal(a, a + 1e-13)  # the check can fail
    assert np.array_equal(ta, tb.numpy())
