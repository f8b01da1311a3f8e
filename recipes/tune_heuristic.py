"""The search behind the ``tuned`` CartPole heuristic: cross-entropy method over linear coefficients.

The lecture's heuristic already balances CartPole-v1 for 500 steps from every start, so the
search asks for more: the highest mean return while a fraction ``--noise-eps`` of actions is
replaced by random ones (robustness), on training seeds ``--seed-base`` onwards, disjoint from
the evaluation seeds (0-9999) used everywhere else.

    python recipes/tune_heuristic.py              # prints the coefficients for CARTPOLE_HEURISTICS["tuned"]
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torchrl.data import Categorical

from pipeline.analysis.evaluation import evaluate
from pipeline.envs import check_env_id
from pipeline.modules.exploration import epsilon_greedy
from pipeline.modules.policies import CARTPOLE_HEURISTICS, linear_policy
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.progress import progress
from pipeline.run.rundir import write_json


@dataclass(frozen=True)
class Config(RunConfig):
    """CEM search for CartPole heuristic coefficients."""

    env_id: str = "CartPole-v1"
    """CartPole id to tune on."""
    generations: int = 8
    """CEM generations."""
    population: int = 24
    """Candidates per generation."""
    elite: int = 6
    """Candidates kept to refit the sampling distribution."""
    episodes: int = 100
    """Episodes per candidate (the same seeds for every candidate)."""
    noise_eps: float = 0.25
    """Fraction of actions replaced by random ones while scoring."""
    seed_base: int = 10_000
    """First training seed (evaluation seeds elsewhere are below 10,000)."""


def score(cfg: Config, weights: torch.Tensor, seed: int) -> float:
    policy = epsilon_greedy(linear_policy(weights.tolist()), Categorical(2), cfg.noise_eps)
    return evaluate(cfg.env_id, policy, cfg.episodes, seed)["returns"].mean().item()


def main(cfg: Config) -> dict:
    check_env_id(cfg.env_id)
    if not cfg.env_id.startswith("CartPole"):
        raise ConfigError(
            f"--env-id must be CartPole-v0 or CartPole-v1 (the heuristic is CartPole's), got {cfg.env_id!r}"
        )
    if cfg.generations < 1 or cfg.episodes < 1:
        raise ConfigError(f"--generations and --episodes must be >= 1, got {cfg.generations}, {cfg.episodes}")
    if not 0 <= cfg.noise_eps <= 1:
        raise ConfigError(f"--noise-eps must be in [0, 1], got {cfg.noise_eps}")
    if not 0 < cfg.elite <= cfg.population:
        raise ConfigError(f"--elite must be in [1, --population={cfg.population}], got {cfg.elite}")
    if cfg.seed_base < 10_000:
        raise ConfigError(f"--seed-base must be >= 10000 (disjoint from evaluation seeds), got {cfg.seed_base}")
    run = start_run(cfg, "tune_heuristic")
    gen = torch.Generator().manual_seed(cfg.seed)
    mean = torch.tensor(CARTPOLE_HEURISTICS["angle_velocity"])
    std = torch.tensor([0.5, 0.5, 0.5, 0.5])
    history = []
    for g in progress(range(cfg.generations), desc="CEM", unit="generation"):
        candidates = mean + std * torch.randn(cfg.population, 4, generator=gen)
        candidates[0] = mean
        seed = cfg.seed_base + g * cfg.episodes
        scores = torch.tensor([score(cfg, w, seed) for w in candidates])
        elite = candidates[scores.argsort(descending=True)[: cfg.elite]]
        mean, std = elite.mean(0), elite.std(0) + 0.02
        history.append(
            {"generation": g, "best": scores.max().item(), "mean": scores.mean().item(), "centre": mean.tolist()}
        )
        print(
            f"gen {g}: best {scores.max():.1f}, mean {scores.mean():.1f}, centre {[round(x, 3) for x in mean.tolist()]}"
        )
    weights = (mean / mean[2]).tolist()  # the scale of a threshold policy is free: theta's weight = 1
    final = score(cfg, torch.tensor(weights), cfg.seed_base + cfg.generations * cfg.episodes)
    lecture = score(
        cfg, torch.tensor(CARTPOLE_HEURISTICS["angle_velocity"]), cfg.seed_base + cfg.generations * cfg.episodes
    )
    summary = {"weights": weights, "noisy_return": final, "lecture_noisy_return": lecture, "history": history}
    write_json(run.dir / "summary.json", summary)
    print(f"tuned coefficients [x, x_dot, theta, theta_dot]: {[round(w, 3) for w in weights]}")
    print(f"mean return at eps={cfg.noise_eps} on fresh training seeds: tuned {final:.1f}, lecture {lecture:.1f}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
