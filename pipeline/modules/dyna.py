"""What a tabular learner remembers besides its Q table: visit counts (for the count-based
exploration bonus) and Dyna-Q's learned model (for planning updates).

Each is a module holding buffers, with its update written once as a pure function of tensors, so
that the Collector chain (``module.update(batch)``) and the fused engine (which calls the same
functions inside its compiled loop) do exactly the same thing.

The learned model is a *sample model* that respects stochastic transitions: for every visited
``(s, a)`` it keeps the last ``slots`` outcomes ``(r, s', terminated)`` seen (a ring), and a
planning update replays one of them, chosen uniformly, for a pair chosen uniformly among the
visited ones (Sutton & Barto's Dyna-Q, section 8.2, with the model of a stochastic env kept
as a sample of recent outcomes instead of the last one only).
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


def model_write(nxt_buf, rew_buf, term_buf, writes, visited, num_visited, pair, nxt, rew, term, live):
    """Write the outcomes of one batch of real transitions into the sample model (pure function).

    Where several transitions share a pair, the first in the batch is written (one write per
    pair and batch, deterministic). Buffers: ``*_buf [P * slots + 1]`` (the last entry takes
    ignored writes), ``writes [P]``, ``visited [P + 1]`` (visited pairs in order of first visit),
    ``num_visited`` (scalar). Returns the new buffers in the same order.
    """
    P = writes.shape[0]
    slots = (nxt_buf.shape[0] - 1) // P
    B = pair.shape[0]
    idx = torch.arange(B, device=pair.device)
    owner = torch.full((P,), B, dtype=torch.long, device=pair.device).scatter_reduce(0, pair, idx, "amin")
    writer = (owner[pair] == idx) & live
    new = writer & (writes[pair] == 0)
    at = torch.where(new, num_visited + new.long().cumsum(0) - 1, P)
    visited = visited.scatter(0, at, pair)
    where = torch.where(writer, pair * slots + writes[pair] % slots, P * slots)
    nxt_buf, rew_buf, term_buf = nxt_buf.scatter(0, where, nxt), rew_buf.scatter(0, where, rew), \
        term_buf.scatter(0, where, term)
    writes = writes.index_add(0, pair, writer.long())
    return nxt_buf, rew_buf, term_buf, writes, visited, num_visited + new.sum()


def model_sample(nxt_buf, rew_buf, term_buf, writes, visited, num_visited, u_pair, u_slot):
    """Planned transitions from uniforms ``u_pair, u_slot [N]``: a visited pair uniformly, then one of
    its stored outcomes uniformly. Returns ``(pair, reward, next_state, terminated, valid)``
    (``valid`` is False while nothing has been visited)."""
    P = writes.shape[0]
    slots = (nxt_buf.shape[0] - 1) // P
    n = num_visited.clamp(min=1)
    pick = (u_pair.double() * n).long().clamp(max=n - 1)
    pair = visited[pick].clamp(max=P - 1)
    filled = writes[pair].clamp(min=1, max=slots)
    slot = (u_slot.double() * filled).long().clamp(max=filled - 1)
    where = pair * slots + slot
    valid = (num_visited > 0) & (pick < num_visited)
    return pair, rew_buf[where], nxt_buf[where], term_buf[where], valid


class VisitCounts(nn.Module):
    """``n(s, a)``: how often each pair was tried (real transitions only)."""

    def __init__(self, num_states: int, num_actions: int):
        super().__init__()
        self.num_actions = num_actions
        self.register_buffer("counts", torch.zeros(num_states * num_actions, dtype=torch.float64))

    def update(self, batch: TensorDictBase, state_key: str = "observation") -> None:
        pair = (batch.get(state_key) * self.num_actions + batch.get("action")).flatten()
        self.counts.copy_(count_visits(self.counts, pair))


class DynaModel(nn.Module):
    """Dyna-Q's learned sample model (see the module docstring).

    Args:
        num_states, num_actions: the table's shape.
        slots: outcomes kept per pair.

    Examples:
        >>> model = DynaModel(4, 2, slots=2)
        >>> batch = TensorDict(observation=torch.tensor([0]), action=torch.tensor([1]),
        ...                    next=TensorDict(observation=torch.tensor([3]), reward=torch.tensor([[1.0]]),
        ...                                    terminated=torch.tensor([[True]]), batch_size=[1]), batch_size=[1])
        >>> model.update(batch)
        >>> planned = model.sample(torch.tensor([0.3]), torch.tensor([0.9]))
        >>> planned["action"].item(), planned["next", "observation"].item()
        (1, 3)
    """

    def __init__(self, num_states: int, num_actions: int, slots: int = 8):
        super().__init__()
        if slots < 1:
            raise ValueError(f"slots must be >= 1, got {slots}")
        P = num_states * num_actions
        self.num_actions, self.slots = num_actions, slots
        self.register_buffer("next_state", torch.zeros(P * slots + 1, dtype=torch.long))
        self.register_buffer("reward", torch.zeros(P * slots + 1, dtype=torch.float64))
        self.register_buffer("terminated", torch.zeros(P * slots + 1, dtype=torch.bool))
        self.register_buffer("writes", torch.zeros(P, dtype=torch.long))
        self.register_buffer("visited", torch.zeros(P + 1, dtype=torch.long))
        self.register_buffer("num_visited", torch.zeros((), dtype=torch.long))

    def buffers_tuple(self) -> tuple:
        return (self.next_state, self.reward, self.terminated, self.writes, self.visited, self.num_visited)

    def set_buffers(self, values) -> None:
        for buf, v in zip(self.buffers_tuple(), values):
            buf.copy_(v)

    def update(self, batch: TensorDictBase, state_key: str = "observation") -> None:
        """Store the outcomes of a batch of real transitions (time order within each env, then env)."""
        s, a = batch.get(state_key).flatten(), batch.get("action").flatten()
        r = batch.get(("next", "reward")).flatten().double()
        s2 = batch.get(("next", state_key)).flatten()
        term = batch.get(("next", "terminated")).flatten()
        live = torch.ones_like(term)
        self.set_buffers(model_write(*self.buffers_tuple(), s * self.num_actions + a, s2, r, term, live))

    def sample(self, u_pair: torch.Tensor, u_slot: torch.Tensor, state_key: str = "observation") -> TensorDict:
        """Planned transitions as a TensorDict with TorchRL's keys (only valid ones)."""
        pair, r, s2, term, valid = model_sample(*self.buffers_tuple(), u_pair, u_slot)
        pair, r, s2, term = pair[valid], r[valid], s2[valid], term[valid]
        n = pair.shape[0]
        return TensorDict({state_key: pair // self.num_actions, "action": pair % self.num_actions,
                           "next": TensorDict({state_key: s2, "reward": r[:, None].float(),
                                               "terminated": term[:, None]}, batch_size=[n])}, batch_size=[n])
