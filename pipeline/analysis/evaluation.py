"""``evaluate``: per-episode returns of a policy, episode ``i`` started from seed ``seed + i``."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.collectors import Evaluator
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType

from pipeline.analysis.stats import summarize
from pipeline.envs import make_env, time_limit

MAX_ENVS_PER_ROLLOUT = 1000


def evaluate(
    env_id: str,
    policy,
    episodes: int,
    seed: int,
    *,
    backend: str = "auto",
    max_episode_steps: int | None = None,
    device=None,
    deterministic: bool = False,
    chunk: int = MAX_ENVS_PER_ROLLOUT,
) -> TensorDict:
    """Evaluate ``policy`` on ``episodes`` episodes of ``env_id``, all at once in a vector env.

    Episode ``i`` runs in sub-env ``i`` of a batched env seeded with ``seed`` (gymnasium gives
    sub-env ``i`` the seed ``seed + i``), so two policies evaluated with the same ``seed`` meet
    the same starts, episode by episode: the lecture's pairing. Each chunk of episodes is one
    ``torchrl.collectors.Evaluator.evaluate_episodes`` call, which also seeds torch's RNG
    (epsilon-greedy draws repeat) and restores it afterwards.

    Args:
        env_id: a gymnasium id (see :func:`pipeline.envs.make_env`).
        policy: a TensorDict module writing ``action``.
        episodes: number of episodes (> 0).
        seed: seed of episode 0.
        backend: passed to :func:`make_env`.
        deterministic: evaluate in TorchRL's deterministic exploration mode (greedy actors,
            no epsilon); default is the policy's own (random) behaviour.
        chunk: most sub-envs in one rollout (bounds memory).

    Returns:
        ``TensorDict`` of batch ``[episodes]``: ``returns`` (float), ``lengths`` (int64),
        ``truncated`` (bool, reached the time limit) and ``seeds`` (int64).
    """
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    limit = time_limit(env_id, max_episode_steps)
    exploration = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
    parts = []
    for start in range(0, episodes, chunk):
        n = min(chunk, episodes - start)
        env = make_env(env_id, num_envs=n, backend=backend, device=device, max_episode_steps=max_episode_steps)
        parts.append(_run(env, policy, n, limit, seed + start, exploration))
        env.close()
    out = TensorDict.cat(parts)
    out["seeds"] = torch.arange(seed, seed + episodes)
    return out


def evaluate_env(env: EnvBase, policy, max_steps: int, seed: int, *, deterministic: bool = True) -> TensorDict:
    """One episode per sub-env of an existing env (e.g. a training recipe's eval env)."""
    exploration = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
    n = env.batch_size.numel() if env.batch_size else 1
    return _run(env, policy, n, max_steps, seed, exploration)


def _run(env: EnvBase, policy, n: int, max_steps: int, seed: int, exploration) -> TensorDict:
    evaluator = Evaluator(env, policy, num_trajectories=n, max_steps=max_steps, exploration_type=exploration)
    try:
        eps = evaluator.evaluate_episodes(seed=seed)
    finally:
        evaluator.shutdown()
    return TensorDict(
        returns=eps["episode_reward"].float().cpu(),
        lengths=eps["episode_length"].cpu(),
        truncated=eps["truncated"].cpu(),
        batch_size=[n],
    )


def plays_summary(returns: torch.Tensor, success_at: float | None, seed: int = 0) -> dict:
    """The coursework report's "100 plays" figures: episodes, mean, std, min, max, var, 95% CI, solved plays.

    The figures are :func:`pipeline.analysis.stats.summarize`'s (the interval: a percentile bootstrap of the
    mean, ``torchrl.collectors.bootstrap_estimate``, seeded, 1,000 resamples); ``solved_plays`` counts plays
    whose return reaches ``success_at`` (CartPole: its time limit).
    """
    returns = torch.as_tensor(returns).float()
    if returns.numel() == 0 or not torch.isfinite(returns).all():
        raise ValueError(f"returns must be a non-empty tensor of finite values, got {returns.tolist()[:5]}...")
    s = summarize(returns, success_at, seed=seed, resamples=1000)
    return {
        "episodes": s["n"],
        **{k: s[k] for k in ("mean", "std", "min", "max")},
        "var": s["std"] ** 2,
        "ci_low": s["ci_low"],
        "ci_high": s["ci_high"],
        "solved_plays": int((returns >= success_at).sum()) if success_at is not None else None,
        "returns": returns.tolist(),
    }
