"""An env's numbers come from its own seed: the same seed under another global torch RNG state gives the same
rollout, another seed gives another one (a same-seed check that sets the global seed before both runs would
pass for an env that ignored its seed). Actions come from a fixed policy, so only the env's draws vary."""

import pytest
import torch

from pipeline.envs import make_env

CASES = [("CartPole-v1", "torch"), ("Pendulum-v1", "torch"), ("CartPole-v1", "gym"), ("Acrobot-v1", "gym")]


def rollout(env_id: str, backend: str, seed: int, global_seed: int) -> torch.Tensor:
    torch.manual_seed(global_seed)
    env = make_env(env_id, num_envs=3, seed=seed, backend=backend, max_episode_steps=15)
    action = env.full_action_spec["action"].zero()  # the same action at every step: the env alone decides
    out = env.rollout(40, lambda td: td.set("action", action), break_when_any_done=False)
    env.close(raise_if_closed=False)
    return out["next", "observation"]


@pytest.mark.parametrize("env_id,backend", CASES, ids=[f"{e} {b}" for e, b in CASES])
def test_the_envs_own_seed_decides_its_numbers(env_id, backend):
    a = rollout(env_id, backend, seed=7, global_seed=0)
    b = rollout(env_id, backend, seed=7, global_seed=12345)
    c = rollout(env_id, backend, seed=8, global_seed=0)
    assert torch.equal(a, b)  # the global RNG does not enter
    assert not torch.allclose(a, c)  # another seed, other starts (and resets after the 15-step limit)
    assert not torch.allclose(a[:, 0], a[:, 16])  # the seeded reset after the limit is a fresh draw, not a replay
