"""Experiment 03: discounted returns G_t for several gammas on real episodes.

python recipes/returns_discounting.py --episodes 10 --seed 0
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch

from pipeline.analysis.episodes import collect_episodes
from pipeline.analysis.returns import discounted_returns
from pipeline.envs import make_env, time_limit
from pipeline.modules.policies import random_policy
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import save_figure, write_json


@dataclass(frozen=True)
class Config(RunConfig):
    """Discounted returns of random-policy episodes."""

    env_id: str = "CartPole-v1"
    """Gymnasium id with a discrete action space."""
    episodes: int = 10
    """Number of episodes."""
    gammas: tuple[float, ...] = (0.0, 0.5, 0.9, 0.95, 0.99, 1.0)
    """Discount factors to compare."""


def validate(cfg: Config) -> None:
    if cfg.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {cfg.episodes}")
    bad = [g for g in cfg.gammas if not 0.0 <= g <= 1.0]
    if bad or not cfg.gammas:
        raise ConfigError(f"--gammas must be a non-empty list of values in [0, 1], got {list(cfg.gammas)}")


def recursion_error(returns: torch.Tensor, rewards: torch.Tensor, mask: torch.Tensor, gamma: float) -> float:
    """Largest ``|G_t - (r_{t+1} + gamma * G_{t+1})|`` inside the episodes (last step: ``G = r``)."""
    nxt = torch.cat([returns[:, 1:], torch.zeros_like(returns[:, :1])], dim=1)
    nxt_in = torch.cat([mask[:, 1:], torch.zeros_like(mask[:, :1])], dim=1)
    expected = rewards + gamma * torch.where(nxt_in, nxt, 0.0)
    return (returns - expected).abs()[mask].max().item()


def main(cfg: Config) -> dict:
    validate(cfg)
    limit = time_limit(cfg.env_id)
    run = start_run(cfg, "returns_discounting")

    # Collect episodes
    env = make_env(cfg.env_id, num_envs=cfg.episodes, device=run.device)
    episodes = collect_episodes(env, random_policy(int(env.action_spec.n), cfg.seed), max_steps=limit, seed=cfg.seed)
    env.close()
    mask = episodes["mask"]
    rewards = torch.where(mask, episodes["next", "reward"].squeeze(-1), 0.0)
    done = episodes["next", "done"].squeeze(-1) | ~mask

    # Returns per gamma, each checked against the recursion
    g0, errors, curves = {}, {}, {}
    for gamma in cfg.gammas:
        returns = discounted_returns(rewards, done, gamma)
        errors[str(gamma)] = recursion_error(returns, rewards, mask, gamma)
        g0[str(gamma)] = returns[:, 0].mean().item()
        curves[gamma] = returns[0, : int(mask[0].sum())]
    worst = max(errors.values())
    if worst > 1e-4:
        raise AssertionError(f"recursion G_t = r + gamma G_(t+1) violated by {worst}")

    lecture = {
        str(g): discounted_returns(torch.ones(5), torch.tensor([0, 0, 0, 0, 1]).bool(), g)[0].item()
        for g in (0.9, 0.99)
    }
    summary = {
        "env_id": cfg.env_id,
        "episodes": cfg.episodes,
        "g0_by_gamma": g0,
        "recursion_max_error": errors,
        "mean_length": episodes["length"][:, 0].float().mean().item(),
        "lecture_five_ones": lecture,
    }

    # Log and plot
    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for gamma, curve in curves.items():
        for t, value in enumerate(curve.tolist()):
            logger.log_scalar(f"eval/gamma_{gamma}/return", value, step=t)
    logger.experiment.close()
    fig, ax = plt.subplots(figsize=(7, 4))
    for gamma, curve in curves.items():
        ax.plot(curve.numpy(), label=f"γ={gamma}")
    ax.set(xlabel="t", ylabel="G_t", yscale="symlog", title=f"Discounted return along episode 0 of {cfg.env_id}")
    ax.legend()
    save_figure(fig, run.dir / "returns_by_gamma.png")
    write_json(run.dir / "summary.json", summary)

    print(f"{'gamma':>6}  mean G_0 over {cfg.episodes} episodes   recursion error")
    for gamma in cfg.gammas:
        print(f"{gamma:>6}  {g0[str(gamma)]:>10.3f}                  {errors[str(gamma)]:.1e}")
    print(
        f"five rewards of 1: G_0 = {lecture['0.9']:.3f} at 0.9 (lecture 4.095), "
        f"{lecture['0.99']:.3f} at 0.99 (lecture 4.901)"
    )
    print(f"run directory: {run.dir}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
