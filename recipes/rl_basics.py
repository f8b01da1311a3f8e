"""Experiment 02: episodes of the random policy — lengths, returns, terminated vs truncated.

python recipes/rl_basics.py --episodes 20 --seed 0
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from pipeline.analysis.episodes import collect_episodes, episode_records, episode_summary
from pipeline.envs import make_env, time_limit
from pipeline.modules.policies import random_policy
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import save_figure, write_json


@dataclass(frozen=True)
class Config(RunConfig):
    """Random-policy episodes on a gymnasium env."""

    env_id: str = "CartPole-v1"
    """Gymnasium id with a discrete action space."""
    episodes: int = 20
    """Number of episodes (run together, one per sub-env)."""


def validate(cfg: Config) -> None:
    if cfg.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {cfg.episodes}")


def main(cfg: Config) -> dict:
    validate(cfg)
    limit = time_limit(cfg.env_id)
    run = start_run(cfg, "rl_basics")

    # Create env and policy
    env = make_env(cfg.env_id, num_envs=cfg.episodes, device=run.device)
    policy = random_policy(int(env.action_spec.n), seed=cfg.seed)

    # Collect the episodes (episode i starts from seed + i)
    episodes = collect_episodes(env, policy, max_steps=limit, seed=cfg.seed)
    env.close()
    per_ep = episode_summary(episodes)
    returns, lengths = per_ep["returns"], per_ep["lengths"].float()

    summary = {
        "env_id": cfg.env_id,
        "episodes": cfg.episodes,
        "mean_return": returns.mean().item(),
        "std_return": returns.std().item() if cfg.episodes > 1 else 0.0,
        "min_return": returns.min().item(),
        "max_return": returns.max().item(),
        "mean_length": lengths.mean().item(),
        "terminated_fraction": per_ep["terminated"].float().mean().item(),
        "truncated_fraction": per_ep["truncated"].float().mean().item(),
        "returns": returns.tolist(),
        "lengths": per_ep["lengths"].tolist(),
    }

    # Log and plot
    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for i, (r, n) in enumerate(zip(returns.tolist(), per_ep["lengths"].tolist(), strict=False)):
        logger.log_scalar("eval/random/episode_return", r, step=i)
        logger.log_scalar("eval/random/episode_length", n, step=i)
    logger.log_histogram("eval/random/return_distribution", returns, step=0, bins="auto")
    logger.experiment.close()

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(returns.numpy(), bins=min(20, max(5, cfg.episodes // 2)), color="tab:blue", edgecolor="k")
    ax.axvline(summary["mean_return"], color="tab:red", label=f"mean {summary['mean_return']:.1f}")
    ax.set(xlabel="episode return", ylabel="episodes", title=f"Random policy on {cfg.env_id}")
    ax.legend()
    save_figure(fig, run.dir / "returns_hist.png")
    write_json(run.dir / "episodes.json", episode_records(episodes))
    write_json(run.dir / "summary.json", summary)

    print(f"{cfg.env_id}: {cfg.episodes} random episodes")
    print(
        f"  return  {summary['mean_return']:.1f} ± {summary['std_return']:.1f} "
        f"(min {summary['min_return']:.0f}, max {summary['max_return']:.0f}); lecture: 22 ± 20"
    )
    print(
        f"  length  {summary['mean_length']:.1f}; terminated {summary['terminated_fraction']:.0%}, "
        f"truncated {summary['truncated_fraction']:.0%}"
    )
    print(f"  run directory: {run.dir}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
