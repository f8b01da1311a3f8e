"""Fixed policies as ``TensorDictModule``s: random, CartPole heuristics, MountainCar and Acrobot.

Every policy reads ``observation`` (any batch shape ``[..., obs_dim]``) and writes an integer
``action`` of shape ``[...]`` in a few tensor operations: no Python loop over the batch.
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn

# Coefficients over [x, x_dot, theta, theta_dot]: push right (1) when w . obs > 0.
CARTPOLE_HEURISTICS: dict[str, tuple[float, float, float, float]] = {
    # the pole's angle only
    "angle": (0.0, 0.0, 1.0, 0.0),
    # the lecture's: theta + 0.5 * theta_dot
    "angle_velocity": (0.0, 0.0, 1.0, 0.5),
    # full state: also pull the cart back towards the centre and damp its velocity
    "full_state": (0.1, 0.5, 1.0, 0.5),
    # the homework's alternative: the lecture's signal plus the cart's velocity
    "cart_velocity": (0.0, 0.5, 1.0, 0.5),
    # found by `python recipes/tune_heuristic.py` (defaults, seed 0): CEM maximising the mean
    # return under 25% random actions on seeds 10,000+, disjoint from the evaluation seeds;
    # 482.1 there against 394.4 for the lecture's (docs/benchmarks.md)
    "tuned": (0.02, 0.13, 1.0, 0.399),
}


class LinearThreshold(nn.Module):
    """``action = 1 if obs @ weights + bias > 0 else 0`` on any batch shape."""

    weights: torch.Tensor
    bias: torch.Tensor

    def __init__(self, weights, bias: float = 0.0):
        super().__init__()
        self.register_buffer("weights", torch.as_tensor(weights, dtype=torch.float32))
        self.register_buffer("bias", torch.as_tensor(bias, dtype=torch.float32))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        if observation.shape[-1] != self.weights.shape[0]:
            raise ValueError(
                f"observation has {observation.shape[-1]} features, the policy expects {self.weights.shape[0]}"
            )
        signal = observation.to(self.weights.dtype) @ self.weights + self.bias
        return (signal > 0).long()


class SignOfFeature(nn.Module):
    """``action = high if obs[..., index] >= 0 else low``: push in the direction of a velocity."""

    def __init__(self, index: int, low: int, high: int):
        super().__init__()
        self.index, self.low, self.high = index, low, high

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        feature = observation[..., self.index]
        return torch.where(feature >= 0, self.high, self.low).long()


class UniformRandom(nn.Module):
    """Uniform actions in ``[0, n)`` from the module's own seeded generator."""

    def __init__(self, num_actions: int, seed: int = 0):
        super().__init__()
        if num_actions < 1:
            raise ValueError(f"num_actions must be >= 1, got {num_actions}")
        self.num_actions = num_actions
        self.generator = torch.Generator()
        self.generator.manual_seed(seed)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        action = torch.randint(self.num_actions, observation.shape[:-1], generator=self.generator)
        return action.to(observation.device)


def _policy(module: nn.Module) -> TensorDictModule:
    return TensorDictModule(module, in_keys=["observation"], out_keys=["action"])


def random_policy(num_actions: int, seed: int = 0) -> TensorDictModule:
    """Uniform random actions, seeded by the policy's own generator."""
    return _policy(UniformRandom(num_actions, seed))


def cartpole_policy(name: str) -> TensorDictModule:
    """One of :data:`CARTPOLE_HEURISTICS` as a policy.

    Examples:
        >>> from tensordict import TensorDict
        >>> policy = cartpole_policy("angle_velocity")
        >>> obs = torch.tensor([[0.0, 0.0, 0.1, 0.0], [0.0, 0.0, -0.1, 0.0]])
        >>> policy(TensorDict(observation=obs, batch_size=[2]))["action"]
        tensor([1, 0])
    """
    if name not in CARTPOLE_HEURISTICS:
        raise ValueError(f"unknown CartPole heuristic {name!r}; choose from {sorted(CARTPOLE_HEURISTICS)}")
    return _policy(LinearThreshold(CARTPOLE_HEURISTICS[name]))


def linear_policy(weights, bias: float = 0.0) -> TensorDictModule:
    """A CartPole-style threshold policy with given coefficients."""
    return _policy(LinearThreshold(weights, bias))


def mountaincar_policy() -> TensorDictModule:
    """MountainCar-v0: push in the direction of the velocity (action 2 right, 0 left)."""
    return _policy(SignOfFeature(index=1, low=0, high=2))


def acrobot_policy() -> TensorDictModule:
    """Acrobot-v1: torque in the direction of the second joint's angular velocity (pumps energy)."""
    return _policy(SignOfFeature(index=5, low=0, high=2))


HEURISTICS_BY_ENV = {
    "CartPole-v0": tuple(CARTPOLE_HEURISTICS),
    "CartPole-v1": tuple(CARTPOLE_HEURISTICS),
    "MountainCar-v0": ("velocity",),
    "Acrobot-v1": ("velocity",),
}


def heuristic_policy(env_id: str, name: str) -> TensorDictModule:
    """The named heuristic for an env id (``velocity`` for MountainCar-v0 and Acrobot-v1)."""
    if env_id.startswith("CartPole"):
        return cartpole_policy(name)
    if name != "velocity" or env_id not in HEURISTICS_BY_ENV:
        known = {k: list(v) for k, v in HEURISTICS_BY_ENV.items()}
        raise ValueError(f"no heuristic {name!r} for {env_id!r}; known: {known}")
    return mountaincar_policy() if env_id == "MountainCar-v0" else acrobot_policy()
