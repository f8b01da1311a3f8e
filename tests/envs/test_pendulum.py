import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs import EnvBase, RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from pipeline.envs import PendulumEnv, make_env
from pipeline.envs.pendulum import pendulum_step


class _Swing(torch.nn.Module):
    """A deterministic torque from the observation, beyond the bounds at times (so the clipping is used)."""

    def forward(self, observation):
        return 3.0 * torch.tanh(-2.0 * observation[..., 1:2] - 0.5 * observation[..., 2:3]) + 0.7


def _policy():
    return TensorDictModule(_Swing(), in_keys=["observation"], out_keys=["action"])


@pytest.mark.parametrize("num_envs", [1, 4])
def test_specs_and_shapes(num_envs):
    env = make_env("Pendulum-v1", num_envs=num_envs, seed=0)
    assert isinstance(env, PendulumEnv)
    check_env_specs(env)
    td = env.rollout(5, break_when_any_done=False)
    batch = () if num_envs == 1 else (num_envs,)
    assert td["observation"].shape == (*batch, 5, 3) and td["next", "reward"].shape == (*batch, 5, 1)


@pytest.mark.parametrize("xp", [np, torch])
def test_step_equals_gymnasium_bit_for_bit_from_the_same_states_and_torques(xp):
    gen = np.random.default_rng(0)
    states = gen.uniform([-7, -8], [7, 8], size=(400, 2))
    torques = gen.uniform(-3, 3, size=(400, 1)).astype(np.float32)  # some beyond +-2: gymnasium clips them
    ref = gym.make("Pendulum-v1").unwrapped
    ref.reset(seed=0)
    expected, rewards = [], []
    for s, u in zip(states, torques, strict=True):
        ref.state = s.copy()
        _, r, *_ = ref.step(u)
        expected.append(ref.state.copy())
        rewards.append(r)
    columns, torque = states.T.copy(), torques[:, 0]
    if xp is torch:
        columns, torque = torch.as_tensor(columns), torch.as_tensor(torque)
    nxt, reward = pendulum_step(columns, torque, xp)
    assert np.array_equal(np.asarray(nxt).T, np.array(expected)) and np.array_equal(np.asarray(reward), rewards)


def test_episodes_equal_plain_gymnasium_step_by_step_resets_and_time_limit_included():
    """Sub-env i against the lecture's loop on gymnasium: reset(seed=11 + i), reset(), then the same torques,
    and reset() after each time limit."""
    env = make_env("Pendulum-v1", num_envs=3, seed=11, backend="torch")
    ours = env.rollout(450, _policy(), break_when_any_done=False)
    assert ours["next", "truncated"].sum() == 6  # two time limits per copy, each followed by a seeded reset
    for i in range(3):
        plain = gym.make("Pendulum-v1")
        plain.reset(seed=11 + i)
        obs, _ = plain.reset()
        for t in range(450):
            assert np.array_equal(ours["observation"][i, t].numpy(), obs), (i, t)
            action = ours["action"][i, t].numpy()
            obs, reward, terminated, truncated, _ = plain.step(action)
            assert np.float32(reward) == ours["next", "reward"][i, t, 0].item() and not terminated
            assert truncated == ours["next", "truncated"][i, t, 0].item()
            if truncated:
                obs, _ = plain.reset()


def test_the_fast_step_equals_torchrl_generic_path_and_the_transform_chain():
    class Generic(PendulumEnv):
        def step_and_maybe_reset(self, tensordict):
            return EnvBase.step_and_maybe_reset(self, tensordict)

    def collect(env):
        collector = Collector(
            env,
            _policy(),
            frames_per_batch=4 * 60,
            total_frames=4 * 60 * 3,
            device="cpu",
            auto_register_policy_transforms=False,
        )
        data = torch.cat(list(collector), -1)
        collector.shutdown()
        return data

    fast = collect(make_env("Pendulum-v1", num_envs=4, seed=5, max_episode_steps=50))
    generic = collect(Generic(4, max_steps=50, seed=5))
    chain = TransformedEnv(PendulumEnv(4, max_steps=None, seed=5), StepCounter(max_steps=50))
    chain.append_transform(RewardSum())
    chained = collect(chain)
    assert fast["next", "truncated"].sum() == 4 * 3
    for key in fast.keys(True, True):
        assert torch.equal(fast[key], generic[key]), key
        assert torch.equal(fast[key], chained[key]), key


@pytest.mark.parametrize(
    "make",
    [
        lambda: make_env("CartPole-v1", num_envs=3, seed=2, max_episode_steps=4),
        lambda: make_env("Pendulum-v1", num_envs=3, seed=2, max_episode_steps=4),
    ],
)
def test_the_fast_step_keeps_other_root_keys_and_a_preset_next_as_the_generic_path_does(make):
    fast, generic = make(), make()
    td_fast, td_generic = fast.reset(), generic.reset()
    for t in range(6):  # through a time limit: the reset branch and the plain one
        for td in (td_fast, td_generic):
            td["action"] = fast.action_spec.zero()
            td["extra"] = torch.full((3, 2), float(t))  # a policy output or recurrent state at the root
            td["next", "hidden"] = torch.full((3, 5), -float(t))  # something written into "next" beforehand
        out_fast, td_fast = fast.step_and_maybe_reset(td_fast)
        out_generic, td_generic = EnvBase.step_and_maybe_reset(generic, td_generic)
        for a, b in ((out_fast, out_generic), (td_fast, td_generic)):
            assert set(a.keys(True, True)) == set(b.keys(True, True)), t
            for key in a.keys(True, True):
                assert torch.equal(a[key], b[key]), (t, key)


def test_a_nan_torque_is_refused_at_the_step_and_the_state_round_trips():
    env = make_env("Pendulum-v1", num_envs=2, seed=0)
    td = env.reset()
    td["action"] = torch.tensor([[0.5], [float("nan")]])
    with pytest.raises(ValueError, match=r"Pendulum-v1: non-finite state after step at step \[0\] in sub-env \[1\]"):
        env.step(td)
    # env_state_dict / load_env_state_dict: a copy continues exactly as the original, sharing no memory
    env.rollout(7, _policy(), break_when_any_done=False)
    saved = env.env_state_dict()
    other = make_env("Pendulum-v1", num_envs=2, seed=99)
    other.load_env_state_dict(saved)
    a = env.rollout(
        250, _policy(), break_when_any_done=False, auto_reset=False, tensordict=env._td(*[env._falses()] * 3)
    )
    b = other.rollout(
        250, _policy(), break_when_any_done=False, auto_reset=False, tensordict=other._td(*[other._falses()] * 3)
    )
    assert torch.equal(a["next", "observation"], b["next", "observation"])
    assert torch.equal(a["next", "episode_reward"], b["next", "episode_reward"])
    assert torch.equal(saved["steps"], torch.full((2,), 7))  # the dict was not written through


def test_an_env_pickles_and_stays_on_its_device():
    import pickle

    env = make_env("CartPole-v1", num_envs=2, seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert torch.equal(clone.reset()["observation"], make_env("CartPole-v1", num_envs=2, seed=0).reset()["observation"])
    assert env.to("cpu") is env
    with pytest.raises(ValueError, match="make one on meta instead"):
        env.to("meta")


def test_a_reset_that_keeps_the_state_continues_the_episodes():
    env = make_env("Pendulum-v1", num_envs=3, seed=1)
    env.rollout(17, _policy(), break_when_any_done=False)
    before = env.state
    kept = env.reset(keep_state=True)
    assert torch.equal(env.state, before)  # no new episode drawn
    assert kept["step_count"].flatten().tolist() == [17, 17, 17] and not kept["done"].any()
    assert torch.equal(kept["observation"][:, 2], before[:, 1].float())  # theta_dot of the kept state
    fresh = env.reset()
    assert fresh["step_count"].flatten().tolist() == [0, 0, 0]
