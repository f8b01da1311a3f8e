"""Spec pieces shared by the custom envs."""

from __future__ import annotations

import torch
from torchrl.data import Categorical, Composite


def done_spec(shape: torch.Size, device) -> Composite:
    """``done``, ``terminated`` and ``truncated`` booleans of shape ``[*shape, 1]``."""
    flag = lambda: Categorical(2, shape=(*shape, 1), dtype=torch.bool, device=device)  # noqa: E731
    return Composite(done=flag(), terminated=flag(), truncated=flag(), shape=shape)
