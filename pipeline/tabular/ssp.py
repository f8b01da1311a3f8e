"""Stochastic shortest path: episodes that always end and whose every step costs, solved undiscounted.

The maze is one: every step pays -1 (-5 into a wall or onto the entrance) until the exit ends the episode.
Undiscounted (gamma = 1), maximising the return is minimising the expected cost to the exit, and the
theory (Bertsekas and Tsitsiklis, *Neuro-Dynamic Programming*, 2.1) asks two things: a *proper* policy exists
(one that ends the episode with probability 1 from every state) and every improper one costs infinitely
(true when every step costs). Then:

- policy iteration from a proper policy stays proper, evaluates each policy exactly (one sparse LU of
  ``(I - P_pi) V = r_pi`` on the states that surely end) and stops at the optimum in a few iterations
  (:func:`policy_iteration`);
- value iteration converges from any start; a sweep that changes ``V`` by ``delta`` leaves it within about
  ``delta * H`` of the fixed point, ``H`` the longest expected episode of the greedy policy (the SSP
  analogue of a discount's ``gamma / (1 - gamma)``), which :func:`~pipeline.tabular.dp.value_iteration`
  takes as its ``horizon``;
- a policy that may never end from a state is worth ``-inf`` there (:func:`ssp_evaluation`).

The episode cap is the horizon of the env, not of the objective: V* here is the uncapped optimum, and the
exact capped figures (success and expected length within the cap) are :mod:`pipeline.tabular.scoring`'s.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch
from scipy.sparse.csgraph import breadth_first_order


def chain(model, pi: np.ndarray):
    """``(P [S, S] csr, p_end [S])``: the continuing transitions of the policy ``pi [S, A]`` and the
    probability that a step from each state ends the episode."""
    S, A, K = model.next.shape
    p = pi[:, :, None] * model.prob.double().numpy()
    cont = p * (~model.done.numpy())
    rows = np.repeat(np.arange(S), A * K)
    P = sp.csr_matrix((cont.reshape(-1), (rows, model.next.numpy().reshape(-1))), shape=(S, S))
    P.sum_duplicates()
    return P, (p * model.done.numpy()).sum((1, 2))


def reach(reverse, sources: np.ndarray) -> np.ndarray:
    """States from which some state in ``sources`` is reachable (``reverse`` = transposed graph)."""
    S = sources.size
    if not sources.any():
        return np.zeros(S, dtype=bool)
    src = np.flatnonzero(sources)
    # a super-source linked to every source, searched on the reversed graph
    link = sp.csr_matrix((np.ones(src.size), (np.full(src.size, S), src)), shape=(S + 1, S + 1))
    graph = sp.bmat([[reverse, None], [None, sp.csr_matrix((1, 1))]]).tocsr() + link
    order = breadth_first_order(graph, S, directed=True, return_predecessors=False)
    out = np.zeros(S + 1, dtype=bool)
    out[order] = True
    return out[:S]


def sure_states(P, p_end: np.ndarray) -> np.ndarray:
    """The states from which the episode ends with probability 1: those that cannot reach (with positive
    probability) a state from which no end is reachable (two backward searches)."""
    reverse = (P > 0).T.tocsr()
    can_end = reach(reverse, p_end > 0)
    return ~reach(reverse, ~can_end)


def factor_on(P, sure: np.ndarray):
    """A solver of ``x = (I - P)^-1 rhs`` on the ``sure`` states (``rhs [S, n]``, NaN elsewhere), factored once (one
    sparse LU) for as many right-hand sides as are asked of it."""
    idx = np.flatnonzero(sure)
    lu = spla.splu((sp.identity(idx.size, format="csc") - P[idx][:, idx]).tocsc()) if idx.size else None

    def solve(rhs: np.ndarray) -> np.ndarray:
        out = np.full(rhs.shape, np.nan)
        if lu is not None:
            out[idx] = lu.solve(np.ascontiguousarray(rhs[idx]))
        return out

    return solve


def solve_on(P, sure: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``x = (I - P)^-1 rhs`` on the ``sure`` states (``rhs [S, n]``), NaN elsewhere."""
    return factor_on(P, sure)(rhs)


def ssp_solver(model, pi: np.ndarray):
    """The undiscounted evaluation of the policy ``pi [S, A]`` as a function of the expected rewards ``r_pi [n, S]``
    (returning ``V [n, S]``): exact where the episode surely ends, ``-inf`` where it may not (every step costs);
    the chain is built and factored once."""
    P, p_end = chain(model, pi)
    sure = sure_states(P, p_end)
    solve = factor_on(P, sure)

    def evaluate(r_pi: np.ndarray) -> np.ndarray:
        V = solve(r_pi.T).T
        V[:, ~sure] = -np.inf
        return V

    return evaluate


def ssp_evaluation(model, pi: np.ndarray, r_pi: np.ndarray) -> np.ndarray:
    """Undiscounted value ``[n, S]`` of the policy ``pi [S, A]`` for the expected rewards ``r_pi [n, S]``:
    exact where the episode surely ends, ``-inf`` where it may not (every step costs)."""
    return ssp_solver(model, pi)(r_pi)


def proper_policy(model) -> torch.Tensor:
    """A proper policy (where one exists): in every state the action most likely to move to a state one
    outcome nearer an episode end (a backward search on the outcome graph), the maze's intended move along
    the shortest path. States that cannot reach an end keep action 0."""
    S, A, K = model.next.shape
    nxt, prob, done = model.next.numpy(), model.prob.double().numpy(), model.done.numpy()
    p_end = (prob * done).sum(2)  # [S, A]
    reached = p_end.max(1) > 0
    policy = np.where(reached, p_end.argmax(1), 0)
    frontier = reached.copy()
    while frontier.any():
        p_near = (prob * (~done & frontier[nxt])).sum(2)  # [S, A]: the probability of a move onto the frontier
        frontier = (p_near.max(1) > 0) & ~reached
        policy = np.where(frontier, p_near.argmax(1), policy)
        reached |= frontier
    return torch.from_numpy(policy.astype(np.int64))


def policy_iteration(model, reward_sa: torch.Tensor, policy: torch.Tensor, max_iter: int = 1000):
    """The undiscounted optimum of the rewards ``reward_sa [S, A]`` by exact policy iteration from the proper
    ``policy [S]``; an action changes only where another is better by more than round-off, so it ends.

    Returns:
        ``(V [S], policy [S], iterations)``.
    """
    S, A, K = model.next.shape
    r = reward_sa.double().numpy()
    nxt, cont = model.next.numpy(), model.prob.double().numpy() * ~model.done.numpy()
    pol = policy.numpy().copy()
    for it in range(1, max_iter + 1):  # noqa: B007 (returned: the iterations taken)
        pi = np.eye(A)[pol]
        V = ssp_evaluation(model, pi, (pi * r).sum(-1)[None])[0]
        Vf = np.where(np.isfinite(V), V, -1e300)
        Q = r + (cont * Vf[nxt]).sum(-1)
        best = Q.argmax(-1)
        here = Q[np.arange(S), pol]
        better = Q[np.arange(S), best] > here + 1e-9 * np.maximum(1.0, np.abs(here))
        if not better.any():
            break
        pol = np.where(better, best, pol)
    return torch.from_numpy(V), torch.from_numpy(pol), it
