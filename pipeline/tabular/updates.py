"""The tabular engine's updates, as plain tensor functions that ``torch.compile`` traces: the TD step of
Q-learning on a batch of transitions, Dyna-Q's rounds of expected planning updates, and the same expected update
swept over every tried pair."""

from __future__ import annotations

import torch
from torch._higher_order_ops import scan

from pipeline.modules.dyna import expected_targets, exploration_bonus, sample_pairs


def td_update(Q, pair, reward, nxt, terminated, gamma, num_actions, alpha_live):
    """One SGD step of the Q-learning TD loss on a batch of transitions (flat table ``Q [S * A]``):
    ``Q[pair] += alpha * mean over duplicates of (target - Q[pair])``. Returns ``(Q, |err| summed)``."""
    target = reward + gamma * (~terminated).to(Q.dtype) * Q.view(-1, num_actions)[nxt].amax(-1)
    err = target - Q[pair]
    count = torch.zeros_like(Q).index_add(0, pair, torch.ones_like(err))
    return Q.index_add(0, pair, alpha_live * err / count[pair]), err.abs().sum()


def plan_rounds(
    Q,
    visits,
    next_state,
    count,
    reward_sum,
    terminated,
    visited,
    num_visited,
    u,
    live,
    num_actions,
    slots,
    gamma,
    bonus,
    recent=None,
):
    """``T`` rounds of ``n * B`` expected planning updates (step size 1) on the learned model
    (:class:`~pipeline.losses.dyna.DynaPlanningLoss` with SGD at ``lr = 1``), ``u [T, n * B]`` the pair draws.

    With ``recent [T, B]`` (the call's own pairs, last step first; -1 where none), the first ``B`` updates of round
    ``t`` are the agents' pairs of step ``T - 1 - t`` instead of draws: one backward replay of each agent's path
    through the learned model, so that what its last steps found (a dead end's cost, the exit) reaches the pairs
    that led there within the call, not after many visits (Lin 1992's backward replay, with expected updates)."""

    def round_(Q, xs):
        ut, rt = xs if recent is not None else (xs, None)
        pair = sample_pairs(visited, num_visited, ut)
        if rt is not None:  # a pair replayed where the step had one, else the draw (a valid pair: same target)
            pair = torch.cat([torch.where(rt >= 0, rt, pair[: rt.shape[0]]), pair[rt.shape[0] :]])
        target = expected_targets(Q, pair, num_actions, gamma, next_state, count, reward_sum, terminated, slots)
        if bonus > 0:
            target = target + exploration_bonus(visits, pair, bonus).to(Q.dtype)
        # step size 1: every drawn pair is set to its target (a pair drawn twice gets the same target)
        target = torch.where(live & (num_visited > 0), target, Q[pair])
        return Q.index_put((pair,), target), torch.zeros((), device=Q.device)

    Q_new, _ = scan(round_, Q.clone().reshape(-1), u if recent is None else (u, recent))
    return Q_new.view_as(Q)


def sweep_updates(Q, visits, model: tuple, sweeps, num_actions, slots, gamma, bonus):
    """``sweeps`` synchronous sweeps of the expected update (step size 1) over every tried pair of the learned model
    (``model``: :meth:`~pipeline.modules.dyna.DynaModel.tensors`): value iteration on the model learned so far, the
    untried pairs keeping their (optimistic) initial values."""
    next_state, count, reward_sum, terminated, visited, num_visited = model
    pair, shape = visited[: int(num_visited)], Q.shape
    Q = Q.clone().reshape(-1)
    extra = exploration_bonus(visits, pair, bonus).to(Q.dtype) if bonus > 0 else 0.0
    for _ in range(sweeps):
        target = expected_targets(Q, pair, num_actions, gamma, next_state, count, reward_sum, terminated, slots)
        Q = Q.index_put((pair,), target + extra)
    return Q.view(shape)
