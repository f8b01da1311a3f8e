"""Environments: the gymnasium factory, the batched torch CartPole, and the maze."""

from pipeline.envs.cartpole import CartPoleEnv, cartpole_step
from pipeline.envs.factory import (
    FiniteObservationCheck,
    check_env_id,
    make_env,
    reward_threshold,
    seed_env,
    time_limit,
)

__all__ = [
    "CartPoleEnv", "FiniteObservationCheck", "cartpole_step", "check_env_id", "make_env",
    "reward_threshold", "seed_env", "time_limit",
]
