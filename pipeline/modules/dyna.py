"""What a tabular learner remembers besides its Q table: visit counts (for the count-based
exploration bonus) and Dyna-Q's learned model (for planning updates).

Each is a module holding buffers whose update is written once, as a function of tensors, so that
the Collector chain (``module.update(batch)``) and the fused engine call the same code.

The learned model counts outcomes: for every tried ``(s, a)`` it keeps up to ``slots`` distinct next
states ``s'`` seen, with how often each came (``count``), the sum of their rewards and whether they
ended the episode. A planning update is an *expected* update on this empirical model,

    Q(s, a) <- sum_j count_j * (mean reward_j + gamma * (1 - terminated_j) * max_a' Q(s'_j, a')) / sum_j count_j

(plus the exploration bonus), for pairs drawn uniformly among the tried ones: Sutton & Barto's
Dyna-Q (section 8.2) with the model of a stochastic env kept as counts, and the full backup of
section 8.5 on it. Outcomes beyond ``slots`` distinct next states of one pair are not stored (the
maze has at most 5, FrozenLake 3, Taxi and CliffWalking 1).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn


def count_visits(counts: torch.Tensor, pair: torch.Tensor, live: torch.Tensor | float = 1.0) -> torch.Tensor:
    """``counts [P]`` plus one per occurrence of each flat pair index in ``pair [B]`` (times ``live``)."""
    ones = torch.ones(pair.shape, dtype=counts.dtype, device=counts.device) * live
    return counts.index_add(0, pair, ones)


def exploration_bonus(counts: torch.Tensor, pair: torch.Tensor, beta: float) -> torch.Tensor:
    """The count-based bonus ``beta / sqrt(n(s, a))`` (``n`` counting this visit), added to the reward."""
    return beta / counts[pair].clamp(min=1.0).sqrt()


class VisitCounts(nn.Module):
    """``n(s, a)``: how often each pair was tried (real transitions only)."""

    counts: torch.Tensor

    def __init__(self, num_states: int, num_actions: int):
        super().__init__()
        self.num_actions = num_actions
        self.register_buffer("counts", torch.zeros(num_states * num_actions, dtype=torch.float64))

    def update(self, batch: TensorDictBase, state_key: str = "observation") -> None:
        pair = (batch.get(state_key) * self.num_actions + batch.get("action")).flatten()
        self.counts.copy_(count_visits(self.counts, pair))


class DynaModel(nn.Module):
    """Dyna-Q's learned outcome-count model (see the module docstring).

    Args:
        num_states, num_actions: the table's shape.
        slots: distinct next states kept per pair.

    Examples:
        >>> model = DynaModel(4, 2, slots=2)
        >>> model.update_from(torch.tensor([1, 1, 1]), torch.tensor([3, 3, 2]), torch.tensor([1.0, 1.0, 0.0]),
        ...                   torch.tensor([True, True, False]))
        >>> model.count.view(8, 2)[1].tolist(), model.num_visited.item()
        ([1.0, 2.0], 1)
    """

    next_state: torch.Tensor
    count: torch.Tensor
    reward_sum: torch.Tensor
    terminated: torch.Tensor
    used: torch.Tensor
    visited: torch.Tensor
    num_visited: torch.Tensor

    def __init__(self, num_states: int, num_actions: int, slots: int = 8):
        super().__init__()
        if slots < 1:
            raise ValueError(f"slots must be >= 1, got {slots}")
        P = num_states * num_actions
        self.num_states, self.num_actions, self.slots = num_states, num_actions, slots
        self.register_buffer("next_state", torch.full((P * slots,), -1, dtype=torch.long))
        self.register_buffer("count", torch.zeros(P * slots, dtype=torch.float64))
        self.register_buffer("reward_sum", torch.zeros(P * slots, dtype=torch.float64))
        self.register_buffer("terminated", torch.zeros(P * slots, dtype=torch.bool))
        self.register_buffer("used", torch.zeros(P, dtype=torch.long))
        self.register_buffer("visited", torch.zeros(P, dtype=torch.long))
        self.register_buffer("num_visited", torch.zeros((), dtype=torch.long))

    def tensors(self) -> tuple:
        """The buffers the planning update reads, in :func:`expected_targets`'s order."""
        return self.next_state, self.count, self.reward_sum, self.terminated, self.visited, self.num_visited

    @torch.no_grad()
    def update_from(
        self, pair: torch.Tensor, next_state: torch.Tensor, reward: torch.Tensor, terminated: torch.Tensor
    ) -> None:
        """Count a batch of real transitions (flat pair indices ``s * A + a``), in place."""
        S, slots = self.num_states, self.slots
        key = pair.long() * S + next_state.long()
        ukey, inv = torch.unique(key, return_inverse=True)  # sorted: grouped by pair
        upair, us2 = ukey // S, ukey % S
        cnt = torch.bincount(inv, minlength=len(ukey)).double()
        rsum = torch.zeros(len(ukey), dtype=torch.float64, device=key.device).index_add(0, inv, reward.double())
        term = torch.zeros(len(ukey), dtype=torch.long, device=key.device).index_add(0, inv, terminated.long()) > 0
        match = self.next_state.view(-1, slots)[upair] == us2[:, None]
        found = match.any(-1)
        new = ~found
        # new outcomes of one pair take its next free slots, in order of next state
        newc = new.long().cumsum(0)
        _, counts = torch.unique_consecutive(upair, return_counts=True)
        group_start = torch.repeat_interleave(torch.cumsum(counts, 0) - counts, counts)
        before = torch.where(group_start > 0, newc[(group_start - 1).clamp(min=0)], 0)
        slot = torch.where(found, match.long().argmax(-1), self.used[upair] + newc - before - 1)
        ok = slot < slots
        flat = (upair * slots + slot)[ok]
        first_visit = (self.used[upair] == 0) & new & ok
        self.next_state[flat] = us2[ok]
        self.count.index_add_(0, flat, cnt[ok])
        self.reward_sum.index_add_(0, flat, rsum[ok])
        self.terminated[flat] |= term[ok]
        self.used.index_add_(0, upair[new & ok], torch.ones_like(upair[new & ok]))
        fresh = torch.unique(upair[first_visit])
        n = int(self.num_visited)
        self.visited[n : n + len(fresh)] = fresh
        self.num_visited += len(fresh)

    def update(self, batch: TensorDictBase, state_key: str = "observation") -> None:
        """Count the real transitions of a collected batch."""
        s, a = batch.get(state_key).flatten(), batch.get("action").flatten()
        self.update_from(
            s * self.num_actions + a,
            batch.get(("next", state_key)).flatten(),
            batch.get(("next", "reward")).flatten(),
            batch.get(("next", "terminated")).flatten(),
        )

    def sample_pairs(self, u: torch.Tensor, state_key: str = "observation") -> TensorDict:
        """Pairs drawn uniformly among the tried ones from uniforms ``u [N]``, as a TensorDict of
        ``state_key`` and ``action`` (empty while nothing was tried)."""
        pair = sample_pairs(self.visited, self.num_visited, u)
        pair = pair[: len(pair) if int(self.num_visited) > 0 else 0]
        return TensorDict(
            {state_key: pair // self.num_actions, "action": pair % self.num_actions}, batch_size=[len(pair)]
        )


def sample_pairs(visited: torch.Tensor, num_visited: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Flat pair indices drawn uniformly among the first ``num_visited`` entries of ``visited``."""
    n = num_visited.clamp(min=1)
    return visited[(u.double() * n).long().clamp(max=n - 1)]


def expected_targets(
    Q: torch.Tensor,
    pair: torch.Tensor,
    num_actions: int,
    gamma: float,
    next_state,
    count,
    reward_sum,
    terminated,
    slots: int,
) -> torch.Tensor:
    """The expected TD target of each pair under the learned model (flat table ``Q [S * A]``)."""
    idx = pair[:, None] * slots + torch.arange(slots, device=pair.device)
    s2, c, rs, t = next_state[idx], count[idx], reward_sum[idx], terminated[idx]
    v = Q.view(-1, num_actions)[s2.clamp(min=0)].amax(-1)
    total = c.sum(-1).clamp(min=1.0)
    return ((rs + gamma * c * (~t).to(c.dtype) * v.to(c.dtype)).sum(-1) / total).to(Q.dtype)
