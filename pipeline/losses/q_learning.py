"""The one-step TD loss for a tabular Q-function: Q-learning, SARSA and Double Q-learning.

``loss = 0.5 * sum_batch w * (Q(s, a) - target)^2`` with the target detached, so that plain
SGD with ``lr = alpha`` performs ``Q(s, a) <- Q(s, a) + alpha * (target - Q(s, a))`` for every
transition in the batch. A batch from B parallel envs can hold the same ``(s, a)`` many times
(an agent bumping into a wall); each of those gets weight ``w = 1 / count``, so the pair moves
once, by ``alpha`` towards the mean of its targets, instead of ``count`` times (which for
``alpha * count > 2`` diverges). With distinct pairs (``w = 1``) it is the textbook update.
"""

from __future__ import annotations

from typing import Literal, get_args

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import LossModule

from pipeline.modules.dyna import VisitCounts, exploration_bonus

Rule = Literal["q_learning", "sarsa", "double_q"]
RULES: tuple[str, ...] = get_args(Rule)


class TabularTDLoss(LossModule):
    """TD loss over a :class:`~pipeline.modules.qtable.QTable` module.

    Args:
        qmodule: ``TensorDictModule`` wrapping a ``QTable`` (reads the state key).
        gamma: discount factor in ``[0, 1]``.
        rule: ``"q_learning"`` (target ``r + gamma max_a' Q(s', a')``), ``"sarsa"`` (target
            ``r + gamma Q(s', a')`` with ``a'`` the next action taken: the batch must be
            ``[..., T]`` in time order; the last step of every row is dropped, and a truncated step, whose ``a'``
            was drawn in the next episode, bootstraps on ``max_a' Q(s', a')``), or
            ``"double_q"`` (two tables; a seeded coin per transition picks the one updated,
            evaluated by the other at its own argmax).

        bonus: ``beta`` of the count-based exploration bonus ``beta / sqrt(n(s, a))`` added to every
            reward, ``n`` read from ``visits`` (which the training loop updates with the real batch
            before calling the loss; planned batches are not visits).
        visits: a :class:`~pipeline.modules.dyna.VisitCounts` (needed when ``bonus > 0``).

    Returns (``forward``): ``loss_td`` plus detached ``td_error`` (mean absolute) and ``q_mean``.
    """

    def __init__(
        self,
        qmodule,
        gamma: float,
        rule: str = "q_learning",
        seed: int = 0,
        bonus: float = 0.0,
        visits: VisitCounts | None = None,
    ):
        super().__init__()
        if not 0.0 <= bonus < float("inf"):
            raise ValueError(f"bonus must be finite and >= 0, got {bonus}")
        if bonus > 0 and visits is None:
            raise ValueError("a bonus > 0 needs visits (a VisitCounts module)")
        self.bonus, self.visits = float(bonus), visits
        if rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        self.qmodule, self.table, self.gamma, self.rule = qmodule, qmodule.module, float(gamma), rule
        if rule == "double_q" and self.table.tables.shape[0] != 2:
            raise ValueError("double_q needs a QTable with num_tables=2")
        self.state_key = qmodule.in_keys[0]
        self.generator = torch.Generator().manual_seed(seed)

    def _gather(self, tensordict: TensorDictBase):
        s = tensordict.get(self.state_key)
        a = tensordict.get("action")
        r = tensordict.get(("next", "reward")).squeeze(-1)
        s2 = tensordict.get(("next", self.state_key))
        terminated = tensordict.get(("next", "terminated")).squeeze(-1)
        return s, a, r, s2, terminated

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        tables = self.table.tables
        s, a, r, s2, terminated = self._gather(tensordict)
        if self.visits is not None and self.bonus > 0:
            flat = (s * tables.shape[-1] + a).flatten()
            r = r + exploration_bonus(self.visits.counts, flat, self.bonus).reshape(r.shape).to(r.dtype)
        keep = 1.0 - terminated.float()
        if self.rule == "sarsa":
            s, a, r, s2, keep = s[..., :-1], a[..., :-1], r[..., :-1], s2[..., :-1], keep[..., :-1]
            a2 = tensordict.get("action")[..., 1:]
            q_next = tables[0][s2, a2].detach()
            # a' after an episode's end belongs to the next episode: a terminated step does not bootstrap, and a
            # truncated one, whose a' from s' was never drawn, bootstraps on the greedy value max_a Q(s', a)
            truncated = tensordict.get(("next", "truncated"), None)
            if truncated is not None:
                cut = truncated.squeeze(-1)[..., :-1]
                q_next = torch.where(cut, tables[0][s2].max(-1).values.detach(), q_next)
            q_sa = tables[0][s, a]
            target = r + self.gamma * keep * q_next
            err = q_sa - target.detach()
        elif self.rule == "q_learning":
            q_sa = tables[0][s, a]
            target = r + self.gamma * keep * tables[0][s2].max(-1).values.detach()
            err = q_sa - target.detach()
        else:
            pick = torch.rand(s.shape, generator=self.generator).to(s.device) < 0.5  # True: update A
            upd = torch.where(pick, 0, 1)
            other = 1 - upd
            best = tables[upd, s2].argmax(-1, keepdim=True)
            q_eval = tables[other, s2].gather(-1, best).squeeze(-1).detach()
            target = r + self.gamma * keep * q_eval
            q_sa = tables[upd, s, a]
            err = q_sa - target.detach()
        pair = s * tables.shape[-1] + a
        if self.rule == "double_q":
            pair = pair + upd * tables.shape[-1] * tables.shape[-2]
        pair = pair.flatten()
        counts = torch.bincount(pair, minlength=0).to(err.dtype)
        weight = (1.0 / counts[pair]).reshape(err.shape)
        loss = 0.5 * (weight * err**2).sum()
        return TensorDict(loss_td=loss, td_error=err.detach().abs().mean(), q_mean=q_sa.detach().mean())
