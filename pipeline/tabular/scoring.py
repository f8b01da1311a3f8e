"""Scoring a learned table against the exact optimum of its MDP.

Every figure is exact (no sampled episodes): the value of the greedy policy from the start
(sparse LU), its normalised gap to ``V*``, its expected steps to the end against the fewest
possible, and the probability that it reaches the goal within the episode cap (the
absorbing chain iterated for ``max_steps`` steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch

from pipeline.run.errors import ConfigError
from pipeline.tabular.dp import (
    _reward_sa,
    expected_steps,
    min_expected_steps,
    policy_evaluation,
    uniform_policy,
    value_iteration,
)
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.ssp import policy_iteration


def start_values(V: torch.Tensor, mdp: FiniteMDP) -> float:
    """Expected value over starts ``e`` of the value from ``e`` (in the MDP variant where ``e`` is the start)."""
    w = mdp.start_prob.double()
    if V.ndim == 2:
        return float((V[torch.arange(len(mdp.starts)), mdp.starts] * w).sum())
    return float((V[mdp.starts] * w).sum())


def normalised_gap(optimal: float, value: float, random: float) -> float:
    """``(V*(start) - V(start)) / (V*(start) - V_random(start))``."""
    return (optimal - value) / (optimal - random) if optimal != random else 0.0


def finite_or_none(x: float):
    return x if math.isfinite(x) else None


def episode_statistics(
    mdp: FiniteMDP, policy: torch.Tensor, steps: int | None = None, tol: float = 1e-12
) -> tuple[float, float]:
    """``(success, expected_length)`` of the deterministic ``policy [S]``'s episodes from the start
    distribution, under the episode cap ``steps`` (default: the MDP's own): the probability of ending
    at the goal within the cap and ``E[min(T, cap)]``, both exact, by iterating the absorbing chain
    (no ill-conditioned solve: a far corner that the policy leaves only by luck counts with its
    probability, as in the env)."""
    steps = mdp.max_steps if steps is None else steps
    S, A, K = mdp.next.shape
    idx = torch.arange(S)
    prob, nxt = mdp.prob[idx, policy].numpy(), mdp.next[idx, policy].numpy()  # [S, K]
    done, succ = mdp.done[idx, policy].numpy(), mdp.success[idx, policy].numpy()
    rows = np.repeat(np.arange(S), K)
    cont = sp.csr_matrix(((prob * ~done).reshape(-1), (rows, nxt.reshape(-1))), shape=(S, S)).T.tocsr()
    win = (prob * succ).sum(-1)
    p = np.zeros(S)
    np.add.at(p, mdp.starts.numpy(), mdp.start_prob.numpy())
    success = length = 0.0
    for _ in range(steps):
        alive = p.sum()
        if alive < tol:
            break
        length += alive
        success += float(win @ p)
        p = cont @ p
    return min(1.0, success), length


@dataclass
class Optimum:
    """What the exact solvers say of an MDP, computed once: ``V*`` (per start variant), the uniform
    random policy's value, and the fewest-expected-steps policy."""

    V_star: torch.Tensor
    optimal_value: float
    random_value: float
    fewest_policy: torch.Tensor
    optimal_expected_steps: float
    vstar_greedy_expected_steps: float
    fewest_steps_policy_gap: float
    optimal_success: float  # V*'s greedy policy's success within the cap

    def summary(self) -> dict:
        return {
            "optimal_value": self.optimal_value,
            "random_value": self.random_value,
            "optimal_expected_steps": self.optimal_expected_steps,
            "vstar_greedy_expected_steps": finite_or_none(self.vstar_greedy_expected_steps),
            "fewest_steps_policy_gap": self.fewest_steps_policy_gap,
            "optimal_success": self.optimal_success,
        }


def solve_optimum(mdp: FiniteMDP, gamma: float) -> Optimum:
    """``V*`` by value iteration, warm-started from the value of the fewest-steps policy (exact, one LU),
    which at a high gamma is the optimum or close to it, so few sweeps remain."""
    model = mdp.dp_model
    steps_min, fewest = min_expected_steps(model)
    fewest_V = policy_evaluation(model, fewest, gamma)
    if gamma == 1.0:  # the stochastic shortest path (pipeline.tabular.ssp): warm start at a proper near-optimum
        check_ssp(mdp)
        V_star, Q_star = ssp_optimum(model, fewest)
    else:
        V_star, Q_star, _ = value_iteration(model, gamma, init=fewest_V)
    S, A = Q_star.shape[-2:]
    optimal = start_values(V_star, mdp)
    random_v = start_values(policy_evaluation(model, uniform_policy(S, A), gamma), mdp)
    vstar_greedy = (Q_star.mean(0) if Q_star.ndim == 3 else Q_star).argmax(-1)  # one policy for all starts
    return Optimum(
        V_star,
        optimal,
        random_v,
        fewest,
        _start_mean(steps_min, mdp),
        _start_mean(expected_steps(model, vstar_greedy), mdp),
        normalised_gap(optimal, start_values(fewest_V, mdp), random_v),
        episode_statistics(mdp, vstar_greedy)[0],
    )


def check_ssp(mdp: FiniteMDP) -> None:
    """Refuse gamma 1 where a step can be free: there an episode that never ends is not worth -inf, and the
    undiscounted optimum need not exist (FrozenLake pays 0 per step)."""
    live = (mdp.prob > 0) & ~mdp.done
    if bool((mdp.reward[live] >= 0).any()):
        raise ConfigError(
            f"gamma 1 (the stochastic shortest path) needs every step that does not end an episode to cost "
            f"(reward < 0); {mdp.name} has free steps: use gamma < 1",
            "gamma",
        )


def ssp_optimum(model, fewest: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Undiscounted ``V*, Q*`` (per reward variant): exact policy iteration on the variants' mean reward from
    the fewest-steps policy, that policy's exact values per variant, then value iteration with the SSP
    stopping rule (its horizon: the policy's longest expected episode)."""
    reward_sa = _reward_sa(model)
    mean_sa = reward_sa.reshape(-1, *reward_sa.shape[-2:]).mean(0)
    _, policy, _ = policy_iteration(model, mean_sa, fewest)
    init = policy_evaluation(model, policy, 1.0)
    steps = expected_steps(model, policy)
    horizon = float(steps[torch.isfinite(steps)].max())
    V_star, Q_star, _ = value_iteration(model, 1.0, init=init, horizon=horizon)
    return V_star, Q_star


def _start_mean(x: torch.Tensor, mdp: FiniteMDP) -> float:
    return float((x[mdp.starts] * mdp.start_prob).sum())


def score_policy(mdp: FiniteMDP, opt: Optimum, policy: torch.Tensor, gamma: float) -> dict:
    """Exact figures of a deterministic policy: value from the start and its normalised gap, success and
    expected episode length within the env's cap (and the length without a cap, inf where some
    reachable state takes over 1e9 steps), the length's ratio to the fewest possible."""
    value = start_values(policy_evaluation(mdp.dp_model, policy, gamma), mdp)
    success, length = episode_statistics(mdp, policy)
    uncapped = _start_mean(expected_steps(mdp.dp_model, policy), mdp)
    return {
        "greedy_success_rate": success,
        "steps_ratio": length / opt.optimal_expected_steps if opt.optimal_expected_steps else None,
        "greedy_expected_steps": length,
        "greedy_expected_steps_uncapped": finite_or_none(uncapped),
        "greedy_value": finite_or_none(value),
        "value_gap": finite_or_none(opt.optimal_value - value),
        "normalised_gap": normalised_gap(opt.optimal_value, value, opt.random_value),
    }


def greedy_path(mdp: FiniteMDP, policy: torch.Tensor, cap: int, seed: int) -> list[int]:
    """The states of one episode of ``policy`` from a start drawn with ``seed``, at most ``cap`` steps
    (for the path picture; the figures above are exact)."""
    g = torch.Generator().manual_seed(seed)
    s = int(mdp.starts[torch.multinomial(mdp.start_prob, 1, generator=g)])
    path = [s]
    for _ in range(cap):
        a = int(policy[s])
        k = int(torch.multinomial(mdp.prob[s, a], 1, generator=g))
        done = bool(mdp.done[s, a, k])
        s = int(mdp.next[s, a, k])
        path.append(s)
        if done:
            break
    return path
