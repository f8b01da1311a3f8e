"""The named policies of the lecture's comparison, built for an env id."""

from __future__ import annotations

from typing import Any

from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical

from pipeline.envs import make_env
from pipeline.modules.exploration import ScheduledEpsilonGreedy, epsilon_greedy
from pipeline.modules.policies import CARTPOLE_HEURISTICS, heuristic_policy, random_policy

EPSILONS = (0.0, 0.05, 0.1, 0.2, 0.4)
DECAY: dict[str, Any] = {"schedule": "exponential", "eps_init": 0.4, "eps_end": 0.0, "decay": 0.99}
"""The decaying schedule of ``decay_<base>``: epsilon = 0.4 * 0.99**t over the steps t of each episode."""


def bases_for(env_id: str) -> tuple[list[str], list[str]]:
    """(heuristics, the heuristics wrapped in epsilon-greedy) for an env id."""
    if env_id.startswith("CartPole"):
        return list(CARTPOLE_HEURISTICS), ["angle_velocity", "full_state", "cart_velocity"]
    return ["velocity"], ["velocity"]


def policy_set(env_id: str, seed: int = 0, epsilons=EPSILONS) -> dict:
    """``{name: policy}``: ``random``, the heuristics, ``egreedy_<base>_<eps>`` and ``decay_<base>``."""
    env = make_env(env_id)
    n = int(env.action_spec.n)
    env.close()
    spec = Categorical(n)
    heuristics, wrapped = bases_for(env_id)
    policies = {"random": random_policy(n, seed)}
    for name in heuristics:
        policies[name] = heuristic_policy(env_id, name)
    for base in wrapped:
        for eps in epsilons:
            policies[f"egreedy_{base}_{eps}"] = epsilon_greedy(heuristic_policy(env_id, base), spec, eps)
        decay = ScheduledEpsilonGreedy(spec, DECAY["eps_init"], DECAY["eps_end"], DECAY["schedule"], DECAY["decay"])
        policies[f"decay_{base}"] = TensorDictSequential(heuristic_policy(env_id, base), decay)
    return policies
