"""Dyna-Q's planning loss: expected TD updates on the learned outcome-count model.

``loss = 0.5 * sum_batch w * (Q(s, a) - target)^2`` with ``target`` the pair's expected TD target
under :class:`~pipeline.modules.dyna.DynaModel` (detached) and ``w = 1 / count`` for a pair drawn
several times; plain SGD with ``lr = 1`` then sets every drawn pair to its expected target, the
full backup on the model (Sutton & Barto, section 8.5).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import LossModule

from pipeline.modules.dyna import DynaModel, VisitCounts, expected_targets, exploration_bonus


class DynaPlanningLoss(LossModule):
    """Planning loss over a :class:`~pipeline.modules.qtable.QTable` module and a learned model.

    Args:
        qmodule: ``TensorDictModule`` wrapping a ``QTable`` (one table).
        model: the learned :class:`DynaModel`.
        gamma: discount factor in ``[0, 1]``.
        bonus, visits: the count-based exploration bonus, as in
            :class:`~pipeline.losses.q_learning.TabularTDLoss`.

    Returns (``forward`` on a TensorDict of drawn pairs, ``observation`` and ``action``):
    ``loss_planning`` plus detached ``td_error``.
    """

    def __init__(self, qmodule, model: DynaModel, gamma: float, bonus: float = 0.0, visits: VisitCounts | None = None):
        super().__init__()
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if bonus > 0 and visits is None:
            raise ValueError("a bonus > 0 needs visits (a VisitCounts module)")
        self.qmodule, self.table, self.model, self.gamma = qmodule, qmodule.module, model, float(gamma)
        self.bonus, self.visits = float(bonus), visits
        self.state_key = qmodule.in_keys[0]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        table = self.table.tables[0]
        A = table.shape[-1]
        pair = (tensordict.get(self.state_key) * A + tensordict.get("action")).flatten()
        m = self.model
        target = expected_targets(
            table.detach().reshape(-1), pair, A, self.gamma, m.next_state, m.count, m.reward_sum, m.terminated, m.slots
        )
        if self.visits is not None and self.bonus > 0:
            target = target + exploration_bonus(self.visits.counts, pair, self.bonus).to(target.dtype)
        err = table.reshape(-1)[pair] - target
        weight = 1.0 / torch.bincount(pair).to(err.dtype)[pair]
        return TensorDict(loss_planning=0.5 * (weight * err**2).sum(), td_error=err.detach().abs().mean())
