"""Environments: the gymnasium factory, the batched torch CartPole, and the maze.

The names below load on first use (PEP 562), so ``import pipeline`` (which registers the maze with
gymnasium) does not import TorchRL.
"""

import importlib

_NAMES = {
    "action_kind": "factory",
    "require_discrete": "factory",
    "require_vector_observation": "factory",
    "CartPoleEnv": "cartpole",
    "PendulumEnv": "pendulum",
    "cartpole_step": "cartpole",
    "FiniteObservationCheck": "factory",
    "check_env_id": "factory",
    "make_env": "factory",
    "reward_threshold": "factory",
    "seed_env": "factory",
    "time_limit": "factory",
}
__all__ = sorted(_NAMES)


def __getattr__(name: str):
    if name in _NAMES:
        return getattr(importlib.import_module(f"pipeline.envs.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'pipeline.envs' has no attribute {name!r}")
