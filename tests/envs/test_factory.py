import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from pipeline.envs import make_env, reward_threshold, time_limit
from pipeline.run.errors import ConfigError


@pytest.mark.parametrize("env_id", ["CartPole-v0", "CartPole-v1", "MountainCar-v0", "Acrobot-v1"])
@pytest.mark.parametrize("num_envs", [1, 3])
def test_envs_pass_specs_and_carry_transforms(env_id, num_envs):
    env = make_env(env_id, num_envs=num_envs, seed=0)
    check_env_specs(env)
    td = env.rollout(5, break_when_any_done=False)
    assert td.shape == ((num_envs, 5) if num_envs > 1 else (5,))
    for key in ("step_count", "episode_reward"):
        assert key in td["next"].keys()
    assert td["observation"].dtype == torch.float32
    env.close()


def test_unknown_id_lists_close_matches():
    with pytest.raises(ValueError, match="CartPole-v1"):
        make_env("CartPole-v9")
    with pytest.raises(ConfigError, match="unknown env id 'NoSuchEnv-v0'"):
        make_env("NoSuchEnv-v0")


def test_a_box_action_space_is_a_bounded_spec_and_discrete_only_learners_refuse_it():
    from torchrl.data import Bounded

    from pipeline.envs import action_kind, require_discrete

    env = make_env("Pendulum-v1", num_envs=3, seed=0)
    assert isinstance(env.action_spec, Bounded) and env.action_spec_unbatched.space.high.item() == 2.0
    env.close()
    assert action_kind("Pendulum-v1") == "continuous" and action_kind("CartPole-v1") == "discrete"
    with pytest.raises(ConfigError, match="needs a discrete action space; 'Pendulum-v1'"):
        require_discrete("Pendulum-v1", "a softmax policy")


@pytest.mark.parametrize("bad", [0, -2, 1.5])
def test_bad_num_envs(bad):
    with pytest.raises(ConfigError, match="num_envs"):
        make_env("CartPole-v1", num_envs=bad)


def test_bad_backend():
    with pytest.raises(ConfigError, match="backend"):
        make_env("CartPole-v1", backend="jax")
    with pytest.raises(ConfigError, match="CartPole"):
        make_env("Acrobot-v1", backend="torch")


def test_nan_observation_names_env_and_step():
    env = make_env("CartPole-v1", num_envs=2, seed=0, backend="gym")
    check = env.transform[-1]
    bad = TensorDict(
        observation=torch.tensor([[0.0, 0, 0, 0], [float("nan"), 0, 0, 0]]),
        step_count=torch.tensor([[3], [9]]),
        batch_size=[2],
    )
    with pytest.raises(
        ValueError, match=r"CartPole-v1: non-finite 'observation' after step at step \[9\] in sub-env \[1\]"
    ):
        check._call(bad)


def test_the_torch_cartpole_refuses_a_non_finite_state_before_any_policy_sees_it():
    env = make_env("CartPole-v1", num_envs=2, seed=0, backend="torch")
    before = env.state
    with pytest.raises(
        ValueError, match=r"CartPole-v1: non-finite state given to set_state at step \[0\] in sub-env \[1\]"
    ):
        env.set_state(torch.tensor([[0.0, 0, 0, 0], [float("inf"), 0, 0, 0]]))
    assert torch.equal(env.state, before)  # the refused state left the env as it was


def test_gym_spaces_are_seeded():
    a = make_env("MountainCar-v0", seed=5)
    b = make_env("MountainCar-v0", seed=5)
    ga, gb = a.base_env._env, b.base_env._env
    assert [ga.action_space.sample() for _ in range(10)] == [gb.action_space.sample() for _ in range(10)]


def test_limits_and_thresholds_from_spec():
    assert time_limit("CartPole-v0") == 200 and time_limit("CartPole-v1") == 500
    assert reward_threshold("CartPole-v1") == 475.0 and reward_threshold("CartPole-v0") == 195.0
    env = make_env("CartPole-v1", max_episode_steps=20, seed=0)
    from pipeline.modules.policies import cartpole_policy

    assert env.rollout(100, cartpole_policy("angle_velocity")).shape[-1] == 20
