"""Experiments 04 + 06 + 07 + 08: random, heuristics and epsilon-greedy on the same seeds, with
honest statistics and TensorBoard.

    python recipes/policy_comparison.py                     # CartPole-v1, every policy, 100 episodes each
    python recipes/policy_comparison.py --preset exp04      # the lecture's exp04: random, heuristic, eps 0/0.1/0.2/0.4
    python recipes/policy_comparison.py --preset exp06      # exp06: random and the heuristics
    python recipes/policy_comparison.py --tags lecture --out runs/lecture3   # exp07: the lecture's TensorBoard names
    python recipes/policy_comparison.py --policies random angle cart_velocity
    python recipes/policy_comparison.py --env-id MountainCar-v0
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import matplotlib

matplotlib.use("Agg")

from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.policy_comparison import lecture_check, report, success_rule
from pipeline.analysis.stats import adjust, compare, episodes_needed, summarize
from pipeline.modules.policy_set import policy_set
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger

# The lecture's experiments as policy sets (CartPole):
# exp04's exploration rates around its heuristic, exp06's heuristics
PRESETS = {
    "exp04": (
        "random",
        "angle_velocity",
        "egreedy_angle_velocity_0.0",
        "egreedy_angle_velocity_0.1",
        "egreedy_angle_velocity_0.2",
        "egreedy_angle_velocity_0.4",
    ),
    "exp06": ("random", "angle", "angle_velocity", "full_state", "tuned"),
}


@dataclass(frozen=True)
class Config(RunConfig):
    """Policy comparison on common seeds."""

    env_id: str = "CartPole-v1"
    """CartPole-v0/v1, MountainCar-v0 or Acrobot-v1."""
    episodes: int = 100
    """Episodes per policy (episode i of every policy starts from seed eval_seed + i)."""
    eval_seed: int = 0
    """Seed of the first episode."""
    reference: str = "angle_velocity"
    """Policy every other one is compared with (velocity for MountainCar/Acrobot)."""
    preset: Literal["all", "exp04", "exp06"] = "all"
    """Which policies: all, exp04 (the lecture's random, heuristic and epsilon 0 / 0.1 / 0.2 / 0.4) or exp06 (random
    and the heuristics); CartPole only."""
    policies: tuple[str, ...] = ()
    """Exactly these policies instead of a preset (names as the summary lists them)."""
    tags: Literal["project", "lecture"] = "project"
    """TensorBoard names: project (eval/<policy>/...) or lecture (EpisodeReturn/<policy>, MeanReturn/<policy>,
    ReturnDistribution/<policy>, as the lecture's log_experiment_results writes them)."""
    power: float = 0.8
    """Target power of the sample-size table."""
    alpha: float = 0.05
    """Significance level."""


def validate(cfg: Config) -> None:
    if cfg.env_id not in ("CartPole-v0", "CartPole-v1", "MountainCar-v0", "Acrobot-v1"):
        raise ConfigError(
            f"--env-id must be CartPole-v0, CartPole-v1, MountainCar-v0 or Acrobot-v1, got {cfg.env_id!r}"
        )
    if cfg.episodes < 2:
        raise ConfigError(f"--episodes must be >= 2 for the tests, got {cfg.episodes}")
    if not 0 < cfg.alpha < 1 or not 0 < cfg.power < 1:
        raise ConfigError(f"--alpha and --power must be in (0, 1), got {cfg.alpha}, {cfg.power}")
    if not 0 <= cfg.eval_seed < 2**31:
        raise ConfigError(f"--eval-seed must be in [0, 2**31), got {cfg.eval_seed}")
    if cfg.preset != "all" and not cfg.env_id.startswith("CartPole"):
        raise ConfigError(
            f"--preset {cfg.preset} is the lecture's CartPole experiment; {cfg.env_id!r} has its own "
            "policies: use --preset all"
        )
    if cfg.preset != "all" and cfg.policies:
        raise ConfigError(f"give --preset {cfg.preset} or --policies, not both")


def chosen_policies(cfg: Config) -> dict:
    """The policies to compare: the preset's, the named ones, or all of the env's (refused names listed)."""
    every = policy_set(cfg.env_id, cfg.seed)
    names = PRESETS.get(cfg.preset, ()) or cfg.policies or tuple(every)
    unknown = [n for n in names if n not in every]
    if unknown:
        raise ConfigError(f"--policies {' '.join(unknown)}: unknown for {cfg.env_id}; one of {sorted(every)}")
    if len(set(names)) < 2:
        raise ConfigError(f"--policies needs at least two different policies, got {list(names)}")
    return {n: every[n] for n in dict.fromkeys(names)}


def tag(cfg: Config, kind: str, policy: str) -> str:
    lecture = {
        "episode_return": "EpisodeReturn",
        "mean_return": "MeanReturn",
        "return_distribution": "ReturnDistribution",
    }
    return f"{lecture[kind]}/{policy}" if cfg.tags == "lecture" else f"eval/{policy}/{kind}"


def main(cfg: Config) -> dict:
    validate(cfg)
    reference = cfg.reference if cfg.env_id.startswith("CartPole") or cfg.reference != "angle_velocity" else "velocity"
    policies = chosen_policies(cfg)
    if reference not in policies:
        raise ConfigError(f"--reference must be one of {sorted(policies)}, got {reference!r}")
    run = start_run(cfg, "policy_comparison")
    success_at, success_text = success_rule(cfg.env_id)

    # Evaluate every policy on the same starts
    t0 = time.perf_counter()
    returns = {name: evaluate(cfg.env_id, p, cfg.episodes, cfg.eval_seed)["returns"] for name, p in policies.items()}
    eval_seconds = time.perf_counter() - t0
    table = {name: {**summarize(r, success_at, seed=cfg.seed), "returns": r.tolist()} for name, r in returns.items()}

    # Compare with the reference, adjust for multiple comparisons, size the samples
    others = [n for n in policies if n != reference]
    comparisons = [{"a": reference, "b": n, **compare(returns[reference], returns[n], seed=cfg.seed)} for n in others]
    for method in ("holm", "bonferroni"):
        for c, p in zip(comparisons, adjust([c["welch_p"] for c in comparisons], method), strict=False):
            c[f"p_{method}"] = p
    power = {f"{c['a']} vs {c['b']}": episodes_needed(c["cohens_d"], cfg.alpha, cfg.power) for c in comparisons}

    # Log to TensorBoard (experiment 07)
    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for name, r in returns.items():
        for i, value in enumerate(r.tolist()):
            logger.log_scalar(tag(cfg, "episode_return", name), value, step=i)
        logger.log_scalar(tag(cfg, "mean_return", name), table[name]["mean"], step=0)
        logger.log_histogram(tag(cfg, "return_distribution", name), r, step=0, bins="auto")
    logger.experiment.close()

    summary = {
        "env_id": cfg.env_id,
        "episodes": cfg.episodes,
        "success": success_text,
        "eval_seconds": eval_seconds,
        "episodes_per_second": cfg.episodes * len(policies) / eval_seconds,
        "policies": table,
        "comparisons": comparisons,
        "power": power,
        "lecture": lecture_check(table, cfg.episodes) if cfg.env_id == "CartPole-v1" else None,
    }
    report(summary, returns, reference, run.dir)
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
