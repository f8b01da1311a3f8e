"""A tabular Q-function as a TensorDict module, and the greedy / epsilon-greedy policies around it."""

from __future__ import annotations

from typing import cast

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Categorical
from torchrl.modules import QValueModule

from pipeline.modules.exploration import EpsilonGreedy


class QTable(nn.Module):
    """``Q[state] -> [num_actions]`` values from ``num_tables`` parameter tables (2 for Double Q).

    The action values are the mean of the tables (Double Q-learning acts on ``(QA + QB) / 2``).
    """

    def __init__(self, num_states: int, num_actions: int, num_tables: int = 1, init: float | torch.Tensor = 0.0):
        super().__init__()
        if num_tables not in (1, 2):
            raise ValueError(f"num_tables must be 1 or 2, got {num_tables}")
        self.num_states, self.num_actions = num_states, num_actions
        shape = (num_tables, num_states, num_actions)
        start = torch.as_tensor(init, dtype=torch.get_default_dtype())  # a number, or [num_states, num_actions]
        self.tables = nn.Parameter(start.expand(shape).clone())

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        if state.dtype.is_floating_point:
            state = state.long()
        if state.shape[-1:] == (1,) and state.ndim > 0:
            state = state.squeeze(-1)
        return self.tables.mean(0)[state]

    @property
    def values(self) -> torch.Tensor:
        """``[num_states, num_actions]`` action values (the mean of the tables), detached."""
        return self.tables.detach().mean(0)


def q_value_module(
    num_states: int,
    num_actions: int,
    num_tables: int = 1,
    state_key: str = "observation",
    init: float | torch.Tensor = 0.0,
) -> TensorDictModule:
    """``state -> action_value`` (TorchRL's key names); ``init``: every entry's initial value, or a
    ``[num_states, num_actions]`` table of them (above the optimum's values: optimistic initial values, which make
    a greedy learner explore)."""
    return TensorDictModule(
        QTable(num_states, num_actions, num_tables, init), in_keys=[state_key], out_keys=["action_value"]
    )


def greedy_policy(qmodule: TensorDictModule) -> TensorDictSequential:
    """``argmax_a Q(s, a)`` through TorchRL's ``QValueModule`` (writes ``action``, ``chosen_action_value``)."""
    num_actions = cast(QTable, qmodule.module).num_actions
    return TensorDictSequential(qmodule, QValueModule(spec=Categorical(num_actions), action_space="categorical"))


def explorative_policy(
    qmodule: TensorDictModule, eps_init: float = 1.0, eps_end: float = 0.0, decay: float = 0.999
) -> TensorDictSequential:
    """Greedy policy followed by epsilon-greedy whose epsilon is ``eps_init * decay**k`` after
    ``k`` calls to ``policy[-1].step()`` (the recipe steps it once per finished episode)."""
    num_actions = cast(QTable, qmodule.module).num_actions
    explore = EpsilonGreedy(Categorical(num_actions), eps_init, eps_end, schedule="exponential", decay=decay)
    return TensorDictSequential(*greedy_policy(qmodule), explore)
