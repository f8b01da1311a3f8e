"""Epsilon-greedy around any policy: TorchRL's ``EGreedyModule`` with constant, linear and
exponential schedules (by step)."""

from __future__ import annotations

import math

import torch
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.data import TensorSpec
from torchrl.modules import EGreedyModule

SCHEDULES = ("constant", "linear", "exponential")


def epsilon_at(step: int, schedule: str, eps_init: float, eps_end: float, decay: float) -> float:
    """Epsilon after ``step`` calls to :meth:`EpsilonGreedy.step`.

    Args:
        schedule: ``"constant"`` (always ``eps_init``), ``"linear"`` (from ``eps_init`` to
            ``eps_end`` over ``decay`` steps) or ``"exponential"`` (``eps_init * decay**step``,
            floored at ``eps_end``).
        decay: the number of steps (linear) or the per-step factor in ``(0, 1]`` (exponential).
    """
    if schedule == "constant":
        return eps_init
    if schedule == "linear":
        return max(eps_end, eps_init - (eps_init - eps_end) * step / decay)
    return max(eps_end, eps_init * math.exp(step * math.log(decay)))


class EpsilonGreedy(EGreedyModule):
    """``EGreedyModule`` whose :meth:`step` follows a named schedule.

    With probability ``eps`` the ``action`` written by the wrapped policy is replaced by a
    uniform draw from ``spec`` (torch's global RNG, seeded by ``seed_everything``).

    Args:
        spec: the action spec to draw random actions from.
        eps_init: epsilon at step 0, in ``[0, 1]``.
        eps_end: the floor of the decaying schedules, in ``[0, eps_init]``.
        schedule: one of :data:`SCHEDULES`.
        decay: steps to reach ``eps_end`` (linear, > 0) or per-step factor (exponential, in (0, 1]).
    """

    def __init__(self, spec: TensorSpec, eps_init: float = 0.1, eps_end: float | None = None,
                 schedule: str = "constant", decay: float = 1000, *, action_key="action"):
        if schedule not in SCHEDULES:
            raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
        if not 0.0 <= eps_init <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {eps_init}")
        eps_end = eps_init if eps_end is None else eps_end
        if not 0.0 <= eps_end <= eps_init:
            raise ValueError(f"eps_end must be in [0, eps_init={eps_init}], got {eps_end}")
        if schedule == "linear" and not decay > 0:
            raise ValueError(f"linear decay needs a positive number of steps, got {decay}")
        if schedule == "exponential" and not 0 < decay <= 1:
            raise ValueError(f"exponential decay factor must be in (0, 1], got {decay}")
        super().__init__(spec, eps_init=float(eps_init), eps_end=float(eps_end),
                         annealing_num_steps=max(1, int(decay) if schedule == "linear" else 1),
                         action_key=action_key)
        self.schedule, self.decay = schedule, float(decay)
        self.register_buffer("steps", torch.zeros((), dtype=torch.int64))

    def step(self, frames: int = 1) -> None:
        """Advance the schedule by ``frames`` steps."""
        self.steps += frames
        eps = epsilon_at(int(self.steps), self.schedule, float(self.eps_init), float(self.eps_end), self.decay)
        self.eps.fill_(eps)


def epsilon_greedy(policy: TensorDictModuleBase, spec: TensorSpec, eps_init: float = 0.1,
                   **kwargs) -> TensorDictSequential:
    """``policy`` followed by :class:`EpsilonGreedy`; the exploration module is ``result[-1]``.

    Examples:
        >>> from pipeline.modules.policies import cartpole_policy
        >>> from torchrl.data import Categorical
        >>> explorer = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.1)
        >>> float(explorer[-1].eps)
        0.1
    """
    return TensorDictSequential(policy, EpsilonGreedy(spec, eps_init, **kwargs))
