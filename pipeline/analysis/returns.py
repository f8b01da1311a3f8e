"""Discounted returns ``G_t = r_{t+1} + gamma * G_{t+1}``, vectorised over a batch of episodes."""

from __future__ import annotations

import torch


def discounted_returns(rewards: torch.Tensor, done: torch.Tensor, gamma: float) -> torch.Tensor:
    """Reward-to-go along the last dimension (time), restarting after every ``done``.

    One reverse scan over time, vectorised over every leading (batch) dimension, so a batch
    of padded episodes or a collector batch holding several episodes per row both work.
    (TorchRL's ``reward2go`` computes the same for ``0 < gamma <= 1`` and is cross-checked in
    the tests; it fails for ``gamma = 0``, which the lecture's table needs.)

    Args:
        rewards: ``[..., T]`` rewards ``r_{t+1}``.
        done: ``[..., T]`` booleans, True where the step ended an episode.
        gamma: discount factor in ``[0, 1]``.

    Returns:
        ``[..., T]`` returns ``G_t`` (float, same dtype as ``rewards``).

    Examples:
        >>> r = torch.ones(5); d = torch.tensor([False] * 4 + [True])
        >>> round(float(discounted_returns(r, d, 0.9)[0]), 3)
        4.095
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    if rewards.shape != done.shape:
        raise ValueError(
            f"rewards and done must have the same shape, got {tuple(rewards.shape)} and {tuple(done.shape)}"
        )
    rewards = rewards if rewards.is_floating_point() else rewards.float()
    keep = (~done.bool()).to(rewards.dtype)
    returns = torch.empty_like(rewards)
    running = torch.zeros_like(rewards[..., 0])
    for t in range(rewards.shape[-1] - 1, -1, -1):
        running = rewards[..., t] + gamma * keep[..., t] * running
        returns[..., t] = running
    return returns
