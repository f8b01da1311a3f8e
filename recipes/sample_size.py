"""Homework: how many episodes are needed to tell two policies apart (power analysis from pilot runs).

python recipes/sample_size.py --a egreedy_angle_velocity_0.1 --b egreedy_angle_velocity_0.2
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.stats import compare, episodes_needed_from_pilot, power_of
from pipeline.modules.policy_set import policy_set
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import save_figure, write_json


@dataclass(frozen=True)
class Config(RunConfig):
    """Sample size for a two-policy comparison, from pilot data."""

    env_id: str = "CartPole-v1"
    """CartPole-v0/v1, MountainCar-v0 or Acrobot-v1."""
    a: str = "egreedy_angle_velocity_0.1"
    """First policy (a name from policy_comparison)."""
    b: str = "egreedy_angle_velocity_0.2"
    """Second policy."""
    pilot: int = 30
    """Pilot episodes per policy."""
    alpha: float = 0.05
    """Significance level."""
    power: float = 0.8
    """Target power."""
    confirm: bool = True
    """Run the comparison again with the episodes found, on fresh seeds."""
    eval_seed: int = 0
    """Seed of the pilot's first episode."""


def main(cfg: Config) -> dict:
    policies = policy_set(cfg.env_id, cfg.seed)
    for name in (cfg.a, cfg.b):
        if name not in policies:
            raise ConfigError(f"unknown policy {name!r}; choose from {sorted(policies)}")
    if cfg.pilot < 2 or not 0 < cfg.alpha < 1 or not 0 < cfg.power < 1:
        raise ConfigError(
            f"need --pilot >= 2 and --alpha, --power in (0, 1), got {cfg.pilot}, {cfg.alpha}, {cfg.power}"
        )
    if not 0 <= cfg.eval_seed < 2**31:
        raise ConfigError(f"--eval-seed must be in [0, 2**31), got {cfg.eval_seed}")
    run = start_run(cfg, "sample_size")
    ra = evaluate(cfg.env_id, policies[cfg.a], cfg.pilot, cfg.eval_seed)["returns"]
    rb = evaluate(cfg.env_id, policies[cfg.b], cfg.pilot, cfg.eval_seed)["returns"]
    plan = episodes_needed_from_pilot(ra, rb, cfg.alpha, cfg.power)
    d, n = plan["pilot_d"], plan["episodes_needed"]
    grid = sorted({2, 5, 10, 20, 30, 50, 75, 100, 150, 200, 300, 500, *([n] if n else [])})
    curve = [(k, power_of(k, d, cfg.alpha)) for k in grid] if d != 0 else [(k, cfg.alpha) for k in grid]
    confirmation = None
    if cfg.confirm and n:
        fresh = cfg.eval_seed + 1_000_000
        ca = evaluate(cfg.env_id, policies[cfg.a], n, fresh)["returns"]
        cb = evaluate(cfg.env_id, policies[cfg.b], n, fresh)["returns"]
        c = compare(ca, cb, seed=cfg.seed)
        confirmation = {
            "episodes": n,
            "welch_p": c["welch_p"],
            "cohens_d": c["cohens_d"],
            "significant": c["welch_p"] < cfg.alpha,
        }

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([k for k, _ in curve], [p for _, p in curve], marker="o")
    ax.axhline(cfg.power, color="gray", ls="--")
    if n:
        ax.axvline(n, color="tab:red", ls=":", label=f"n = {n}")
        ax.legend()
    ax.set(
        xscale="log",
        xlabel="episodes per policy",
        ylabel="power",
        title=f"{cfg.a} vs {cfg.b}: pilot d = {d:.2f}, alpha {cfg.alpha}",
    )
    save_figure(fig, run.dir / "power_curve.png")
    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for k, p in curve:
        logger.log_scalar("eval/power_by_episodes", p, step=k)
    logger.experiment.close()

    summary = {
        "env_id": cfg.env_id,
        "a": cfg.a,
        "b": cfg.b,
        **plan,
        "power_curve": curve,
        "confirmation": confirmation,
        "pilot_mean_a": ra.mean().item(),
        "pilot_mean_b": rb.mean().item(),
    }
    write_json(run.dir / "summary.json", summary)
    print(f"pilot ({cfg.pilot} episodes each): {cfg.a} {ra.mean():.1f}, {cfg.b} {rb.mean():.1f}, Cohen's d {d:.2f}")
    print(f"episodes per policy for {cfg.power:.0%} power at alpha {cfg.alpha}: {n if n else 'never (d = 0)'}")
    print("power by episodes: " + ", ".join(f"{k}: {p:.2f}" for k, p in curve))
    if confirmation:
        verdict = "significant" if confirmation["significant"] else "not significant"
        print(
            f"confirmation on fresh seeds with {n} episodes: p = {confirmation['welch_p']:.2g} ({verdict}), "
            f"d = {confirmation['cohens_d']:.2f}"
        )
    print(f"run directory: {run.dir}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
