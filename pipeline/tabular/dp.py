"""Exact dynamic programming on a known tabular model: value iteration, policy evaluation,
expected steps to the goal. Vectorised in torch over states, actions, outcomes and a batch
of MDP variants (the maze's possible entrances).

A model is ``next [S, A, K]`` (state after outcome ``k`` of action ``a`` in ``s``),
``prob [S, A, K]``, ``reward [..., S, A, K]`` and ``done [S, A, K]`` (the outcome ends the
episode). The maze gives ``K = 4`` moves; FrozenLake up to 3 slips.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import torch

from pipeline.envs.maze.table import move_prob_of
from pipeline.tabular import ssp


@dataclass
class TabularModel:
    """General model: outcome ``k`` of action ``a`` in state ``s``."""

    next: torch.Tensor
    prob: torch.Tensor
    reward: torch.Tensor
    done: torch.Tensor

    @property
    def num_states(self) -> int:
        return self.next.shape[0]

    def backup(self, V: torch.Tensor, gamma: float) -> torch.Tensor:
        """``Q[..., s, a] = sum_k prob * (reward + gamma * (1 - done) * V[..., next])``."""
        v_next = V[..., self.next]  # [..., S, A, K]
        return (self.prob * (self.reward + gamma * (~self.done) * v_next)).sum(-1)


@dataclass
class MovesModel:
    """A grid model whose outcomes are moves: ``next [S, K]``, ``done [S, K]``, ``reward [..., S, K]``
    depend on the state and the move only, ``moves [A, K]`` = P(move | action) on the action only.

    The backup gathers ``S x K`` values instead of ``S x A x K`` and mixes them with one matmul.
    """

    next_sk: torch.Tensor
    done_sk: torch.Tensor
    reward_sk: torch.Tensor
    moves: torch.Tensor

    def __post_init__(self):
        self.moves = self.moves.double()
        self.reward_sk = self.reward_sk.double()
        self._reward_sa = self.reward_sk @ self.moves.T  # [..., S, A]
        self._cont = (~self.done_sk).double()

    @property
    def num_states(self) -> int:
        return self.next_sk.shape[0]

    def backup(self, V: torch.Tensor, gamma: float) -> torch.Tensor:
        return self._reward_sa + gamma * (V[..., self.next_sk] * self._cont) @ self.moves.T

    @property
    def next(self):
        S, K = self.next_sk.shape
        return self.next_sk[:, None, :].expand(S, self.moves.shape[0], K)

    @property
    def prob(self):
        S = self.next_sk.shape[0]
        return self.moves[None].expand(S, *self.moves.shape)

    @property
    def done(self):
        S, K = self.next_sk.shape
        return self.done_sk[:, None, :].expand(S, self.moves.shape[0], K)


def maze_model(env_model, move_prob: float | None = None, *, slip: float | None = None) -> MovesModel:
    """The model of a :class:`~pipeline.envs.maze.MazeModel`, one MDP per possible entrance.

    ``reward_sk`` has shape ``[E, S, 4]``: variant ``e`` charges -5 for stepping onto entrance ``e``;
    ``move_prob`` is the probability of the intended move (the coursework's "slip", also accepted by that name).
    """
    return MovesModel(
        env_model.next_state,
        env_model.terminal,
        env_model.rewards_for_entrance(env_model.entrances),
        env_model.move_probabilities(move_prob_of(move_prob, slip, 0.6)),
    )


def gym_model(env) -> TabularModel:
    """The model of a gymnasium toy-text env from ``env.unwrapped.P`` (FrozenLake, CliffWalking, Taxi)."""
    P = env.unwrapped.P
    S, A = len(P), len(P[0])
    K = max(len(P[s][a]) for s in P for a in P[s])
    nxt = torch.zeros(S, A, K, dtype=torch.long)
    prob = torch.zeros(S, A, K, dtype=torch.float64)
    reward = torch.zeros(S, A, K, dtype=torch.float64)
    done = torch.ones(S, A, K, dtype=torch.bool)
    for s in P:
        for a in P[s]:
            for k, (p, s2, r, d) in enumerate(P[s][a]):
                nxt[s, a, k], prob[s, a, k], reward[s, a, k], done[s, a, k] = s2, p, r, d
    return TabularModel(nxt, prob, reward, done)


def value_iteration(
    model: TabularModel,
    gamma: float,
    tol: float = 1e-8,
    max_iter: int = 100_000,
    init: torch.Tensor | None = None,
    horizon: float | None = None,
):
    """``V*`` and ``Q*`` by value iteration, to within ``tol * max(1, max |V|)`` of the fixed point.

    ``init``: the starting ``V`` (default 0); the value of a good policy there saves most sweeps.
    At ``gamma = 1`` (a stochastic shortest path, :mod:`pipeline.tabular.ssp`) the error after a sweep
    that changed ``V`` by ``delta`` is about ``delta * horizon``, ``horizon`` the longest expected episode
    of a near-optimal policy (needed there); below 1 it is ``delta * gamma / (1 - gamma)``.

    Returns:
        ``(V [..., S], Q [..., S, A], iterations)``.
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"value iteration needs gamma in [0, 1], got {gamma}")
    if gamma == 1.0 and not (horizon is not None and 0 < horizon < float("inf")):
        raise ValueError(f"value iteration at gamma 1 needs a finite horizon > 0, got {horizon}")
    if hasattr(model, "chunk"):  # the maze's entrance variants, a chunk at a time (``init``: every variant's)
        from pipeline.tabular.variants import chunks

        parts = [
            value_iteration(part, gamma, tol, max_iter, None if init is None else init[sl], horizon)
            for sl, part in chunks(model)
        ]
        return torch.cat([V for V, _, _ in parts]), torch.cat([Q for _, Q, _ in parts]), max(i for *_, i in parts)
    m = _double(model)
    V = torch.zeros(*_batch(m), m.num_states, dtype=torch.float64)
    if init is not None:
        V = V + init.double()
    # stop when the error bound factor * delta is below tol * scale
    factor = horizon if gamma == 1.0 else gamma / (1.0 - gamma) if gamma > 0 else 0.0
    for it in range(1, max_iter + 1):  # noqa: B007 (returned: the iterations taken)
        Q = m.backup(V, gamma)
        V_new = Q.max(-1).values
        delta = (V_new - V).abs().max().item()
        V = V_new
        if delta * factor <= tol * max(1.0, V.abs().max().item()):
            break
    return V, Q, it


def policy_evaluation(model: TabularModel, policy: torch.Tensor, gamma: float) -> torch.Tensor:
    """Exact value ``V^pi [..., S]`` of a tabular policy: one sparse LU solve of
    ``(I - gamma * P_pi) V = r_pi``, every reward variant (the maze's entrances) a right-hand side.
    At ``gamma = 1`` the solve is on the states from which the episode surely ends, and the others are
    worth ``-inf`` (:func:`~pipeline.tabular.ssp.ssp_evaluation`: every step costs).

    Args:
        policy: ``[S]`` actions (deterministic) or ``[S, A]`` action probabilities.
    """
    solve = policy_solver(model, policy, gamma)
    if hasattr(model, "chunk"):  # the maze's entrance variants: every variant's values, a chunk at a time
        from pipeline.tabular.variants import chunks

        return torch.cat([solve(part) for _, part in chunks(model)])
    return solve(_double(model))


def policy_solver(model: TabularModel, policy: torch.Tensor, gamma: float):
    """:func:`policy_evaluation` factored once: a function of a model with the same dynamics as ``model`` (a chunk
    of its reward variants, :mod:`pipeline.tabular.variants`) that returns its ``V^pi [..., S]``."""
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"policy evaluation needs gamma in [0, 1], got {gamma}")
    m = _double(model)
    S, A, K = m.next.shape
    pi = _as_probs(policy, A)
    if gamma == 1.0:
        evaluate = ssp.ssp_solver(m, pi.numpy())
        solve = lambda rhs: evaluate(rhs.T).T  # noqa: E731 (rhs [S, n] -> V [S, n])
    else:
        cont = (pi[:, :, None] * m.prob * (~m.done)).numpy()
        rows = np.repeat(np.arange(S), A * K)
        P = sp.csr_matrix((cont.reshape(-1), (rows, m.next.numpy().reshape(-1))), shape=(S, S))
        solve = spla.splu((sp.identity(S, format="csc") - gamma * P).tocsc()).solve

    def values(variants) -> torch.Tensor:
        r_pi = (pi * _reward_sa(variants)).sum(-1)  # [..., S]
        batch = r_pi.shape[:-1]
        V = solve(np.ascontiguousarray(r_pi.reshape(-1, S).T.numpy()))
        return torch.from_numpy(np.ascontiguousarray(V.T)).reshape(*batch, S)

    return values


def _reward_sa(m) -> torch.Tensor:
    """Expected reward ``[..., S, A]`` of each action."""
    if isinstance(m, MovesModel):
        return m._reward_sa
    return (m.prob * m.reward).sum(-1)


def expected_steps(model: TabularModel, policy: torch.Tensor) -> torch.Tensor:
    """Expected number of steps to the end of the episode under ``policy``, from every state.

    Solves ``T = 1 + P_pi T`` exactly (sparse LU) on the states from which the episode ends
    with probability 1; states that may never end get ``inf``, and so do states whose time is
    astronomically long (over 1e9, where the solve is ill-conditioned) or that can reach one.
    """
    S, A, K = model.next.shape
    P, p_end = ssp.chain(model, _as_probs(policy, A).numpy())
    idx = np.flatnonzero(ssp.sure_states(P, p_end))
    T = np.full(S, np.inf)
    if idx.size:
        M = (sp.identity(idx.size, format="csc") - P[idx][:, idx]).tocsc()
        sol = spla.spsolve(M, np.ones(idx.size))
        # a policy that fights its own drift has astronomically long (ill-conditioned) times:
        # report those as inf instead of round-off
        resid = np.abs(M @ sol - 1.0)
        bad = ~np.isfinite(sol) | (sol < 1.0) | (sol > 1e9) | (resid > 1e-6 * np.maximum(1.0, np.abs(sol)))
        T[idx] = sol
        if bad.any():
            # the solve is not to be trusted next to such a state either: every state that can reach
            # one (with positive probability) gets inf too, not a round-off value below the truth
            flagged = np.zeros(S, dtype=bool)
            flagged[idx[bad]] = True
            T[ssp.reach((P > 0).T.tocsr(), flagged)] = np.inf
    return torch.from_numpy(np.asarray(T, dtype=np.float64))


def min_expected_steps(model) -> tuple[torch.Tensor, torch.Tensor]:
    """The fewest expected steps to an episode end from every state, and a policy achieving it.

    The stochastic shortest-path problem (cost 1 per step, no discount) by exact policy iteration
    from a proper policy (:mod:`pipeline.tabular.ssp`); the policy is then evaluated by :func:`expected_steps`.

    Returns:
        ``(steps [S], policy [S])``.
    """
    cost = -torch.ones(model.num_states, model.next.shape[1], dtype=torch.float64)
    _, policy, _ = ssp.policy_iteration(model, cost, ssp.proper_policy(model))
    return expected_steps(model, policy), policy


def _double(model):
    if not isinstance(model, TabularModel):  # a MovesModel, or the maze's entrance variants: float64 already
        return model
    return TabularModel(model.next, model.prob.double(), model.reward.double(), model.done)


def _batch(model) -> torch.Size:
    if isinstance(model, MovesModel):
        return model.reward_sk.shape[:-2]
    return model.reward.shape[:-3]


def _as_probs(policy: torch.Tensor, num_actions: int) -> torch.Tensor:
    if policy.ndim == 1:
        return torch.nn.functional.one_hot(policy.long(), num_actions).double()
    return policy.double()


def uniform_policy(num_states: int, num_actions: int) -> torch.Tensor:
    return torch.full((num_states, num_actions), 1.0 / num_actions, dtype=torch.float64)
