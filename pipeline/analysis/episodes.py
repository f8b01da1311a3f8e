"""Whole episodes from an env and a policy, as one padded ``[N, T]`` TensorDict."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type


def collect_episodes(env: EnvBase, policy, *, max_steps: int, seed: int | None = None) -> TensorDictBase:
    """Run one episode in every sub-env of ``env`` (one for an unbatched env).

    Args:
        env: an env from :func:`pipeline.envs.make_env` (batch ``[]`` or ``[N]``).
        policy: a TensorDict module writing ``action``.
        max_steps: cap on the episode length (the env's time limit).
        seed: if given, ``env.set_seed(seed)`` first (sub-env ``i`` starts from seed ``seed + i``).

    Returns:
        a TensorDict of batch ``[N, T]`` (T the longest episode) with the rollout's keys
        (``observation``, ``action``, ``("next", "reward")``, ``("next", "terminated")``,
        ``("next", "truncated")``, ...), ``mask`` (True on the steps of the episode) and
        ``length`` (the episode's length, repeated along T: ``episodes["length"][:, 0]``).
    """
    if seed is not None:
        env.set_seed(seed)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        rollout = env.rollout(max_steps, policy, break_when_any_done=False, break_when_all_done=True)
    if not env.batch_size:
        rollout = rollout.unsqueeze(0)
    done = rollout.get(("next", "done")).squeeze(-1).to(torch.int64)
    mask = done.cumsum(-1) - done == 0  # steps up to and including the first done
    length = mask.sum(-1)
    rollout.set("mask", mask)
    rollout.set("length", length.unsqueeze(-1).expand_as(mask))
    return rollout


def episode_records(episodes: TensorDictBase) -> list[dict]:
    """The episodes as plain dicts (the lecture's ``episode_data``), ready for JSON."""
    records = []
    for i in range(episodes.shape[0]):
        n = int(episodes["mask"][i].sum())
        ep = episodes[i, :n]
        records.append(
            {
                "length": n,
                "return": float(ep["next", "reward"].sum()),
                "terminated": bool(ep["next", "terminated"][-1]),
                "truncated": bool(ep["next", "truncated"][-1]),
                "observations": torch.cat([ep["observation"], ep["next", "observation"][-1:]]).tolist(),
                "actions": ep["action"].tolist(),
                "rewards": ep["next", "reward"].squeeze(-1).tolist(),
            }
        )
    return records


def episode_summary(episodes: TensorDictBase) -> TensorDict:
    """Per-episode ``returns``, ``lengths``, ``terminated`` and ``truncated``, each ``[N]``."""
    mask = episodes["mask"]
    rewards = torch.where(mask, episodes["next", "reward"].squeeze(-1), 0.0)
    last = episodes["length"][:, 0] - 1
    idx = torch.arange(episodes.shape[0])
    return TensorDict(
        returns=rewards.sum(-1),
        lengths=episodes["length"][:, 0],
        terminated=episodes["next", "terminated"].squeeze(-1)[idx, last],
        truncated=episodes["next", "truncated"].squeeze(-1)[idx, last],
        batch_size=episodes.shape[:1],
    )
