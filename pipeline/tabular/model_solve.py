"""Planning to convergence on the learned model: the Q table set to the exact optimum of the MDP the agents have
learned so far (:class:`~pipeline.modules.dyna.DynaModel`'s outcome counts), by policy iteration.

Dyna-Q's planning updates back values up one pair at a time, and where the optimistic start is far above the truth
they count down: a pair that loops (a wall bumped, a dead end walked back and forth) loses a few units an update,
so at size 300-500 a dead end's cost reaches its entrance only after thousands of updates. An exact solve of the
learned model does it at once. The model is the counts and nothing else (the learner never reads the true
transition table), with one addition that keeps it optimistic and every policy proper: each pair has a
pseudo-outcome of weight ``prior`` that ends the episode with the pair's initial value (the optimistic start, e.g.
the Manhattan bound), so an untried pair is worth its initial value, a pair tried ``n`` times is worth
``(n * empirical + prior * initial) / (n + prior)``, and a region whose ways out the agents have not yet seen
(pairs tried once or twice, each of whose slips has not come up) is worth little instead of ``-inf``: no policy is
improper, so every evaluation is one sparse LU of ``(I - gamma P_pi) V = r_pi`` and policy iteration may start at
any policy (the table's greedy one). The model-based interval-estimation family (Strehl and Littman 2008) with a
pseudo-count prior; Sutton and Barto 8.2's Dyna with its planning run to convergence.

``max_iter`` policy iterations a solve (3: the next solve goes on from the greedy policy of the table it set).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch

from pipeline.modules.dyna import DynaModel

PRIOR = 0.01  # weight of the pseudo-outcome that ends at the initial value (docs/reproduction/maze.md)
MAX_ITER = 3  # policy iterations a solve


def solve_learned(
    model: DynaModel,
    init: torch.Tensor,
    policy: torch.Tensor,
    gamma: float = 1.0,
    prior: float = PRIOR,
    max_iter: int = MAX_ITER,
) -> tuple[torch.Tensor, int]:
    """Policy iteration on the learned model from ``policy [S]``, the pseudo-outcome ending at ``init [S, A]``.

    Returns ``(Q [S, A] float64, iterations)``: ``Q`` of the last policy evaluated, one backup of its values (the
    exact optimum of the learned model when the iterations ended before ``max_iter``)."""
    if not prior > 0 or max_iter < 1:
        raise ValueError(f"need prior > 0 and max_iter >= 1, got {prior} and {max_iter}")
    S, A, slots = model.num_states, model.num_actions, model.slots
    K = max(int(model.used.max()), 1)  # the outcome slots any pair has used
    nxt = model.next_state.view(S, A, slots)[..., :K].clamp(min=0).cpu().numpy()
    count = model.count.view(S, A, slots)[..., :K].cpu().numpy()
    ends = model.terminated.view(S, A, slots)[..., :K].cpu().numpy()
    total = count.sum(-1) + prior
    r = model.reward_sum.view(S, A, slots)[..., :K].sum(-1).cpu().numpy() + prior * init.double().cpu().numpy()
    r = r / total  # [S, A]: the expected reward, the pseudo-outcome's initial value in it
    cont = gamma * np.where(ends, 0.0, count) / total[..., None]  # [S, A, K]: discounted continuing outcomes
    pol, states = policy.cpu().numpy().astype(np.int64), np.arange(S)
    eye, rows = sp.identity(S, format="csc"), np.repeat(states, K)
    for it in range(1, max_iter + 1):  # noqa: B007 (returned: the iterations taken)
        c, keep = cont[states, pol].reshape(-1), count[states, pol].reshape(-1) > 0
        P = sp.csc_matrix((c[keep], (rows[keep], nxt[states, pol].reshape(-1)[keep])), shape=(S, S))
        V = spla.splu(eye - P).solve(r[states, pol])
        Q = r + (cont * V[nxt]).sum(-1)
        here = Q[states, pol]
        best = Q.argmax(-1)
        better = Q[states, best] > here + 1e-9 * np.maximum(1.0, np.abs(here))  # round-off never switches
        if not better.any():
            break
        pol = np.where(better, best, pol)
    return torch.from_numpy(Q), it
