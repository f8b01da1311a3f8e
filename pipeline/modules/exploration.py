"""Epsilon-greedy around any policy: TorchRL's ``EGreedyModule`` with constant, linear and
exponential schedules (by step)."""

from __future__ import annotations

import math

import torch
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.data import TensorSpec
from torchrl.modules import EGreedyModule

SCHEDULES = ("constant", "linear", "exponential")


def exponential(step, eps_init, eps_end, log_decay, exp=math.exp, maximum=max):
    """The exponential schedule, ``max(eps_end, eps_init * decay**step)`` as ``exp(step * log(decay))``: the one
    formula, for Python numbers (``math.exp``, ``max``) and tensors (``torch.exp``, ``torch.maximum``; the
    tabular engine's compiled loop)."""
    return maximum(eps_init * exp(step * log_decay), eps_end)


def epsilon_tensor(steps: torch.Tensor, eps_init, eps_end, log_decay: float) -> torch.Tensor:
    """:func:`exponential` for a tensor of step counts (``eps_init``, ``eps_end`` numbers or float64 tensors)."""
    steps = steps.to(torch.float64)
    return exponential(
        steps, eps_init, torch.as_tensor(eps_end, dtype=torch.float64), log_decay, torch.exp, torch.maximum
    )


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
    if schedule != "exponential":
        raise ValueError(f"schedule must be 'constant', 'linear' or 'exponential', got {schedule!r}")
    return exponential(step, eps_init, eps_end, math.log(decay))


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

    def __init__(
        self,
        spec: TensorSpec,
        eps_init: float = 0.1,
        eps_end: float | None = None,
        schedule: str = "constant",
        decay: float = 1000,
        *,
        action_key="action",
    ):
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
        super().__init__(
            spec,
            eps_init=float(eps_init),
            eps_end=float(eps_end),
            annealing_num_steps=max(1, int(decay) if schedule == "linear" else 1),
            action_key=action_key,
        )
        self.schedule, self.decay = schedule, float(decay)
        self.register_buffer("steps", torch.zeros((), dtype=torch.int64))

    def step(self, frames: int = 1) -> None:
        """Advance the schedule by ``frames`` steps."""
        self.steps += frames
        eps = epsilon_at(int(self.steps), self.schedule, float(self.eps_init), float(self.eps_end), self.decay)
        self.eps.fill_(eps)


def epsilon_greedy(
    policy: TensorDictModuleBase, spec: TensorSpec, eps_init: float = 0.1, **kwargs
) -> TensorDictSequential:
    """``policy`` followed by :class:`EpsilonGreedy`; the exploration module is ``result[-1]``.

    Examples:
        >>> from pipeline.modules.policies import cartpole_policy
        >>> from torchrl.data import Categorical
        >>> explorer = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.1)
        >>> round(float(explorer[-1].eps), 6)  # a float32 buffer
        0.1
    """
    return TensorDictSequential(policy, EpsilonGreedy(spec, eps_init, **kwargs))


def epsilon_schedule(steps: torch.Tensor, schedule: str, eps_init: float, eps_end: float, decay: float) -> torch.Tensor:
    """:func:`epsilon_at` for a tensor of step counts."""
    steps = steps.to(torch.float64)
    if schedule == "constant":
        return torch.full_like(steps, eps_init)
    if schedule == "linear":
        return (eps_init - (eps_init - eps_end) * steps / decay).clamp(min=eps_end)
    return epsilon_tensor(steps, eps_init, eps_end, math.log(decay))


class ScheduledEpsilonGreedy(EpsilonGreedy):
    """Epsilon-greedy whose epsilon is read per env from the tensordict, so it works inside one
    batched rollout where every sub-env has its own clock:

    - ``clock="step_count"``: epsilon follows the schedule over the steps of each episode;
    - ``clock="env_index"``: sub-env ``i`` plays at ``schedule(i)`` (episode ``i`` of a run,
      when episodes run side by side, one per sub-env).
    """

    def __init__(
        self,
        spec: TensorSpec,
        eps_init: float,
        eps_end: float,
        schedule: str,
        decay: float,
        clock: str = "step_count",
        **kwargs,
    ):
        super().__init__(spec, eps_init, eps_end, schedule, decay, **kwargs)
        if clock not in ("step_count", "env_index"):
            raise ValueError(f"clock must be 'step_count' or 'env_index', got {clock!r}")
        self.clock = clock
        if clock == "step_count":
            self.in_keys = [*self.in_keys, "step_count"]  # type: ignore[has-type]  # set by TorchRL's module

    def current_epsilon(self, tensordict) -> torch.Tensor:
        shape = tensordict.batch_size
        if self.clock == "step_count":
            steps = tensordict.get("step_count").reshape(shape)
        else:
            steps = torch.arange(shape.numel()).reshape(shape) if len(shape) else torch.zeros(())
        return epsilon_schedule(steps, self.schedule, float(self.eps_init), float(self.eps_end), self.decay)

    def forward(self, tensordict):
        from torchrl.envs.utils import ExplorationType, exploration_type

        if exploration_type() not in (ExplorationType.RANDOM, None):
            return tensordict
        action = tensordict.get(self.action_key)
        eps = self.current_epsilon(tensordict).to(action.device)
        explore = torch.rand(tensordict.batch_size, device=action.device, dtype=torch.float64) < eps
        spec = self.spec[self.action_key] if hasattr(self.spec, "keys") else self.spec
        random = spec.rand(tensordict.batch_size).to(action.device)
        tensordict.set(self.action_key, torch.where(explore, random, action))
        return tensordict
