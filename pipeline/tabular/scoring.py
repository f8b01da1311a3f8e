"""Scoring a learned table against the exact optimum of its MDP.

Every figure is exact (no sampled episodes): the value of the greedy policy from the start
(sparse LU), its normalised gap to ``V*``, its expected steps to the end against the fewest
possible, and the probability that it reaches the goal within the episode cap (the
absorbing chain iterated for ``max_steps`` steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import torch

from pipeline.run.errors import ConfigError
from pipeline.tabular.dp import (
    expected_steps,
    min_expected_steps,
    policy_solver,
    uniform_policy,
    value_iteration,
)
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.ssp import policy_iteration
from pipeline.tabular.variants import at_starts, chunks, mean_reward_sa, over_variants


def start_mean(at_start: torch.Tensor, mdp: FiniteMDP) -> float:
    """Expected value over starts ``e`` of ``at_start[e]``, the value from ``e`` (in the variant where ``e`` is the
    start)."""
    return float((at_start * mdp.start_prob.double()).sum())


def policy_value(mdp: FiniteMDP, policy: torch.Tensor, gamma: float) -> float:
    """The exact value of ``policy`` from the start distribution, one sparse LU for every variant's solve."""
    return start_mean(over_variants(mdp.dp_model, mdp.starts, policy_solver(mdp.dp_model, policy, gamma))[0], mdp)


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
    success, length, _, _ = chain_iteration(mdp, policy, steps, tol)
    return success, length


def chain_iteration(
    mdp: FiniteMDP,
    policy: torch.Tensor,
    steps: int | None = None,
    tol: float = 1e-12,
    work: int | None = None,
    stop: Callable[[float, float, float, int], bool] | None = None,
) -> tuple[float, float, float, int]:
    """:func:`episode_statistics` stopped after ``work`` steps of the chain if that comes first (or, every 1,024
    steps, once ``stop(success, length, alive, n)`` says the bounds decide what its caller asks): ``(success so far,
    E[min(T, n)], the probability still alive, n)``. Then success within the cap is in ``[success, success +
    alive]`` and ``E[min(T, cap)]`` in ``[length, length + alive * (cap - n)]``, exact bounds."""
    steps = mdp.max_steps if steps is None else steps
    S, A, K = mdp.next.shape
    idx = torch.arange(S)
    prob, nxt = mdp.prob[idx, policy].numpy(), mdp.next[idx, policy].numpy()  # [S, K]
    done, succ = mdp.done[idx, policy].numpy(), mdp.success[idx, policy].numpy()
    rows = np.repeat(np.arange(S), K)
    cont = sp.csr_matrix(((prob * ~done).reshape(-1), (rows, nxt.reshape(-1))), shape=(S, S)).T.tocsr()
    win = (prob * succ).sum(-1)
    goal = np.flatnonzero(win)  # the few states next to the goal: a dense ``win @ p`` (BLAS) took ~10 ms a step here
    win = win[goal]
    p = np.zeros(S)
    np.add.at(p, mdp.starts.numpy(), mdp.start_prob.numpy())
    success = length = 0.0
    n, limit = 0, steps if work is None else min(steps, work)
    for n in range(limit + 1):
        alive = p.sum()
        if (
            alive < tol
            or n == limit
            or (stop is not None and n > 0 and n % 1024 == 0 and stop(success, length, alive, n))
        ):
            break
        length += float(alive)
        success += float((win * p[goal]).sum())
        p = cont @ p
    return min(1.0, success), length, float(alive) if alive >= tol and n < steps else 0.0, n


@dataclass
class Optimum:
    """What the exact solvers say of an MDP, computed once: ``V*`` (its mean over the start variants, for the maps),
    the uniform random policy's value, and the fewest-expected-steps policy."""

    V_star: torch.Tensor  # [S]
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
            "random_value": finite_or_none(self.random_value),
            "optimal_expected_steps": self.optimal_expected_steps,
            "vstar_greedy_expected_steps": finite_or_none(self.vstar_greedy_expected_steps),
            "fewest_steps_policy_gap": finite_or_none(self.fewest_steps_policy_gap),
            "optimal_success": self.optimal_success,
        }


def solve_optimum(mdp: FiniteMDP, gamma: float, elements: int | None = None) -> Optimum:
    """``V*`` by value iteration, warm-started from the value of the fewest-steps policy (exact, one LU),
    which at a high gamma is the optimum or close to it, so few sweeps remain. The maze's entrance variants are
    solved ``elements`` (variants x states) at a time (:mod:`pipeline.tabular.variants`)."""
    model, size = mdp.dp_model, {} if elements is None else {"elements": elements}
    S, A = mdp.num_states, mdp.num_actions
    steps_min, fewest = min_expected_steps(model)
    fewest_values = policy_solver(model, fewest, gamma)
    random_v = random_value(mdp, gamma, **size)
    horizon, init_values = None, fewest_values
    if gamma == 1.0:  # the stochastic shortest path (pipeline.tabular.ssp): warm start at a proper near-optimum
        check_ssp(mdp)
        horizon, init_values = ssp_start(model, fewest, mean_reward_sa(model, **size))
    optimal, fewest_at, count = [], [], 0
    V_sum: Any = 0.0
    Q_sum: Any = 0.0
    for variants, part in chunks(model, **size):
        fewest_V = fewest_values(part)
        V, Q, _ = value_iteration(part, gamma, init=fewest_V if gamma < 1.0 else init_values(part), horizon=horizon)
        optimal.append(at_starts(V, mdp.starts[variants]))
        fewest_at.append(at_starts(fewest_V, mdp.starts[variants]))
        V_sum, Q_sum = V_sum + V.reshape(-1, S).sum(0), Q_sum + Q.reshape(-1, S, A).sum(0)
        count += V.reshape(-1, S).shape[0]
    optimal_v = start_mean(torch.cat(optimal), mdp)
    vstar_greedy = (Q_sum / count).argmax(-1)  # one policy for all starts
    return Optimum(
        V_sum / count,
        optimal_v,
        random_v,
        fewest,
        _start_mean(steps_min, mdp),
        _start_mean(expected_steps(model, vstar_greedy), mdp),
        normalised_gap(optimal_v, start_mean(torch.cat(fewest_at), mdp), random_v),
        episode_statistics(mdp, vstar_greedy)[0],
    )


def random_value(mdp: FiniteMDP, gamma: float, **size) -> float:
    """The uniform random walk's exact value from the start; NaN at gamma 1 where its episodes are beyond the
    solver's precision (over 1e9 expected steps, :func:`~pipeline.tabular.dp.expected_steps`: from size ~250 on),
    where the sparse LU's answer is round-off (at size 300 it came out positive, above ``V*``)."""
    uniform = uniform_policy(mdp.num_states, mdp.num_actions)
    if gamma == 1.0 and not math.isfinite(_start_mean(expected_steps(mdp.dp_model, uniform), mdp)):
        return math.nan
    solve = policy_solver(mdp.dp_model, uniform, gamma)
    return start_mean(over_variants(mdp.dp_model, mdp.starts, solve, **size)[0], mdp)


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


def ssp_start(model, fewest: torch.Tensor, mean_sa: torch.Tensor):
    """Where undiscounted value iteration starts, and its horizon: exact policy iteration on the variants' mean
    reward ``mean_sa`` from the fewest-steps policy, whose exact values (per variant) are the start, and whose
    longest expected episode is the SSP stopping rule's horizon."""
    _, policy, _ = policy_iteration(model, mean_sa, fewest)
    steps = expected_steps(model, policy)
    return float(steps[torch.isfinite(steps)].max()), policy_solver(model, policy, 1.0)


def _start_mean(x: torch.Tensor, mdp: FiniteMDP) -> float:
    return float((x[mdp.starts] * mdp.start_prob).sum())


# how far the recipe's judge iterates a policy's chain before it reports bounds instead (judge_steps)
JUDGE_STEPS_MIN, JUDGE_STEPS_PER_FEWEST = 100_000, 30


def judge_steps(mdp: FiniteMDP, opt: Optimum) -> int | None:
    """The recipe's work limit for :func:`score_policy`: ``max(100,000, 30 x the fewest expected steps)`` steps of the
    chain, None (to the cap) where the cap is below it (every maze up to size 100). A policy whose episodes still
    loop iterates to the cap (10 x size^2: 2.5 million steps at 500, about an hour of the judge), so past the limit
    the judge reports exact bounds."""
    limit = max(JUDGE_STEPS_MIN, math.ceil(JUDGE_STEPS_PER_FEWEST * opt.optimal_expected_steps))
    return None if limit >= mdp.max_steps else limit


def score_policy(
    mdp: FiniteMDP, opt: Optimum, policy: torch.Tensor, gamma: float, work: int | None = None, stop=None
) -> dict:
    """Exact figures of a deterministic policy: value from the start and its normalised gap, success and
    expected episode length within the env's cap (and the length without a cap, inf where some
    reachable state takes over 1e9 steps), the length's ratio to the fewest possible.

    With ``work``, the chain is iterated at most that many steps: where episodes are still alive then, success and
    the expected steps are lower bounds, and ``bounds`` gives the interval each is in (None: exact); ``stop`` ends
    the chain earlier where its bounds already decide a question (:func:`chain_iteration`)."""
    success, length, alive, n = chain_iteration(mdp, policy, work=work, stop=stop)
    bounds = None
    if alive > 0:
        hi = length + alive * (mdp.max_steps - n)
        bounds = {"judged_steps": n, "alive": alive, "success": [success, min(1.0, success + alive)]}
        bounds |= {
            "expected_steps": [length, hi],
            "steps_ratio": [length / opt.optimal_expected_steps, hi / opt.optimal_expected_steps],
        }
    uncapped = _start_mean(expected_steps(mdp.dp_model, policy), mdp)
    # undiscounted, a policy whose episodes may never end (or take over 1e9 steps: round-off) has no value to show
    value = math.nan if gamma == 1.0 and not math.isfinite(uncapped) else policy_value(mdp, policy, gamma)
    return {
        "greedy_success_rate": success,
        "steps_ratio": length / opt.optimal_expected_steps if opt.optimal_expected_steps else None,
        "greedy_expected_steps": length,
        "greedy_expected_steps_uncapped": finite_or_none(uncapped),
        "greedy_value": finite_or_none(value),
        "value_gap": finite_or_none(opt.optimal_value - value),
        "normalised_gap": finite_or_none(normalised_gap(opt.optimal_value, value, opt.random_value)),
        "bounds": bounds,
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
