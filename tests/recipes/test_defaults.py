"""A2C's advantage stage as the recipe builds it, against a hand computation: GAE's lambda and the advantage
normalisation from the defaults (CartPole's lambda 1 without normalisation, Pendulum's lambda 0.9) and from the
flags (lambda 0.8 with normalisation).

The recipe's ``GAE`` is replaced, in its module, by a subclass that keeps a frozen copy of itself (its critic
included) and the first batch it advanced, with its output; the test then runs that copy on a hand-made
trajectory (a termination and a truncation in it) and checks both against GAE computed here, by its definition.
"""

from __future__ import annotations

import copy
import sys

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives.value import GAE

from tests.conftest import load_recipe, run_recipe

TINY = [
    *("--frames", "40", "--num-envs", "2", "--steps", "20", "--hidden", "8"),
    *("--eval-every", "0", "--eval-episodes", "1", "--test-episodes", "2", "--no-progress"),
]


def hand_gae(reward, value, next_value, done, terminated, gamma, lmbda, normalise):
    """GAE by its definition, over the last (time) dim: delta_t = r_t + gamma (1 - terminated_t) V(s_t+1) - V(s_t),
    A_t = delta_t + gamma lambda (1 - done_t) A_t+1; normalised: (A - mean) / std over the whole batch."""
    advantage = torch.zeros_like(reward)
    running = torch.zeros_like(reward[..., 0])
    for t in reversed(range(reward.shape[-1])):
        delta = reward[..., t] + gamma * (~terminated[..., t]) * next_value[..., t] - value[..., t]
        running = delta + gamma * lmbda * (~done[..., t]) * running
        advantage[..., t] = running
    return (advantage - advantage.mean()) / advantage.std() if normalise else advantage


@pytest.fixture
def recorded_gae(monkeypatch):
    load_recipe("a2c_cartpole")
    seen = {}

    class RecordingGAE(GAE):
        def forward(self, tensordict=None, **kwargs):
            frozen = None if "module" in seen else copy.deepcopy(self)  # its critic before any update
            out = super().forward(tensordict, **kwargs)
            if frozen is not None:
                seen.update(module=frozen, batch=tensordict.clone())
            return out

    monkeypatch.setattr(sys.modules["_recipe_a2c_cartpole"], "GAE", RecordingGAE)
    return seen


def check(module, batch, gamma, lmbda, normalise):
    value, next_value = values_of(module, batch)
    expected = hand_gae(
        batch["next", "reward"].squeeze(-1),
        value,
        next_value,
        batch["next", "done"].squeeze(-1),
        batch["next", "terminated"].squeeze(-1),
        gamma,
        lmbda,
        normalise,
    )
    torch.testing.assert_close(batch["advantage"].squeeze(-1), expected, rtol=1e-4, atol=1e-5)
    return value, next_value


def hand_made(obs_dim: int) -> TensorDict:
    """Two envs, six steps: env 0 terminates at step 2 (and restarts), env 1 is truncated at step 3."""
    gen = torch.Generator().manual_seed(0)
    obs = torch.randn(2, 7, obs_dim, generator=gen) * 0.1
    done = torch.zeros(2, 6, 1, dtype=torch.bool)
    terminated = done.clone()
    done[0, 2] = terminated[0, 2] = True
    done[1, 3] = True  # truncated: the value of s_t+1 still bootstraps, the trace stops
    td = TensorDict(
        observation=obs[:, :-1],
        next=TensorDict(
            observation=obs[:, 1:],
            reward=torch.tensor([[1.0, 0.5, -1.0, 2.0, 0.0, 1.5], [0.2, 1.0, 1.0, -0.5, 3.0, 1.0]]).unsqueeze(-1),
            done=done,
            terminated=terminated,
            truncated=done & ~terminated,
            batch_size=[2, 6],
        ),
        batch_size=[2, 6],
    )
    return td


CASES = [
    # (flags, gamma, lambda, normalise): the defaults as the recipe resolves them, and the flags
    pytest.param([], 0.99, 1.0, False, id="CartPole defaults: lambda 1, not normalised"),
    pytest.param(["--env-id", "Pendulum-v1"], 0.9, 0.9, False, id="Pendulum defaults: lambda 0.9"),
    pytest.param(["--gae-lambda", "0.8", "--normalize-advantage"], 0.99, 0.8, True, id="lambda 0.8, normalised"),
]


@pytest.mark.parametrize("flags,gamma,lmbda,normalise", CASES)
def test_the_recipes_advantage_is_gae_with_its_lambda_and_normalisation(
    tmp_path, recorded_gae, flags, gamma, lmbda, normalise
):
    run_recipe("a2c_cartpole", *TINY, *flags, "--out", str(tmp_path / "run"))
    module, batch = recorded_gae["module"], recorded_gae["batch"]

    # the run's first batch, as the recipe advanced it
    assert batch.batch_size == torch.Size([2, 20])
    value, _ = check(module, batch, gamma, lmbda, normalise)
    torch.testing.assert_close(batch["state_value"].squeeze(-1), value)

    # a hand-made trajectory through the same advantage stage: a termination and a truncation
    td = hand_made(batch["observation"].shape[-1])
    with torch.no_grad():
        module(td)
    check(module, td, gamma, lmbda, normalise)
    # the check tells these settings apart (another lambda, or normalisation flipped, fails it)
    args = [td["next", "reward"].squeeze(-1), *values_of(module, td), td["next", "done"].squeeze(-1)]
    args.append(td["next", "terminated"].squeeze(-1))
    for other in ((gamma, 0.5, normalise), (gamma, lmbda, not normalise)):
        assert not torch.allclose(td["advantage"].squeeze(-1), hand_gae(*args, *other), atol=1e-3)


def values_of(module, td):
    with torch.no_grad():
        v = module.value_network(TensorDict(observation=td["observation"], batch_size=td.batch_size))
        nv = module.value_network(TensorDict(observation=td["next", "observation"], batch_size=td.batch_size))
    return v["state_value"].squeeze(-1), nv["state_value"].squeeze(-1)
