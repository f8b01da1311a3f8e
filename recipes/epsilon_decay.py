"""Homework: epsilon schedules (constant, linear, exponential) over a run of episodes, and what
the decay buys, measured with the comparison statistics.

Episode ``i`` of a run plays at ``epsilon_i = schedule(i)`` around a heuristic; all episodes of
all schedules start from the same seeds (``eval_seed + i``), so the schedules are paired.

    python recipes/epsilon_decay.py --episodes 200
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch
from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical

from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.stats import adjust, compare, summarize
from pipeline.modules.exploration import ScheduledEpsilonGreedy, epsilon_schedule
from pipeline.modules.policies import CARTPOLE_HEURISTICS, cartpole_policy
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import save_figure, write_json


@dataclass(frozen=True)
class Config(RunConfig):
    """Epsilon schedules over a run of episodes."""

    env_id: str = "CartPole-v1"
    """CartPole-v0 or CartPole-v1."""
    base: str = "angle_velocity"
    """The CartPole heuristic wrapped in epsilon-greedy."""
    episodes: int = 200
    """Episodes in a run."""
    eps_init: float = 0.4
    """Epsilon of episode 0 (and of the constant schedule)."""
    eps_end: float = 0.0
    """Floor of the decaying schedules."""
    exp_decay: float = 0.98
    """Per-episode factor of the exponential schedule."""
    eval_seed: int = 0
    """Seed of episode 0."""


def validate(cfg: Config) -> None:
    if not cfg.env_id.startswith("CartPole"):
        raise ConfigError(f"--env-id must be CartPole-v0 or CartPole-v1, got {cfg.env_id!r}")
    if cfg.base not in CARTPOLE_HEURISTICS:
        raise ConfigError(f"--base must be one of {tuple(CARTPOLE_HEURISTICS)}, got {cfg.base!r}")
    if not 0 <= cfg.eval_seed < 2**31:
        raise ConfigError(f"--eval-seed must be in [0, 2**31), got {cfg.eval_seed}")
    if cfg.episodes < 4:
        raise ConfigError(f"--episodes must be >= 4, got {cfg.episodes}")
    if not 0 <= cfg.eps_end <= cfg.eps_init <= 1 or not 0 < cfg.exp_decay <= 1:
        raise ConfigError(
            f"need 0 <= --eps-end <= --eps-init <= 1 and 0 < --exp-decay <= 1, got "
            f"{cfg.eps_end}, {cfg.eps_init}, {cfg.exp_decay}"
        )


def main(cfg: Config) -> dict:
    validate(cfg)
    run = start_run(cfg, "epsilon_decay")
    schedules = {
        "constant": ("constant", cfg.episodes),
        "linear": ("linear", cfg.episodes),
        "exponential": ("exponential", cfg.exp_decay),
    }
    results, eps_curves = {}, {}
    index = torch.arange(cfg.episodes)
    for name, (kind, decay) in schedules.items():
        explore = ScheduledEpsilonGreedy(Categorical(2), cfg.eps_init, cfg.eps_end, kind, decay, clock="env_index")
        policy = TensorDictSequential(cartpole_policy(cfg.base), explore)
        results[name] = evaluate(cfg.env_id, policy, cfg.episodes, cfg.eval_seed, chunk=cfg.episodes)["returns"]
        eps_curves[name] = epsilon_schedule(index, kind, cfg.eps_init, cfg.eps_end, decay)

    late = slice(cfg.episodes // 2, None)
    table = {
        n: {
            "all": summarize(r, seed=cfg.seed),
            "second_half": summarize(r[late], seed=cfg.seed),
            "mean_epsilon": eps_curves[n].mean().item(),
            "returns": r.tolist(),
        }
        for n, r in results.items()
    }
    comparisons = [
        {"a": n, "b": "constant", **compare(results[n], results["constant"], seed=cfg.seed)}
        for n in ("linear", "exponential")
    ]
    for c, p in zip(comparisons, adjust([c["welch_p"] for c in comparisons], "holm"), strict=False):
        c["p_holm"] = p

    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for name, r in results.items():
        for i, (value, eps) in enumerate(zip(r.tolist(), eps_curves[name].tolist(), strict=False)):
            logger.log_scalar(f"train/{name}/episode_return", value, step=i)
            logger.log_scalar(f"train/{name}/epsilon", eps, step=i)
    logger.experiment.close()

    fig, axes = plt.subplots(len(results), 1, figsize=(8, 2.6 * len(results)), sharex=True)
    for ax, (name, r) in zip(axes, results.items(), strict=False):
        ax.plot(r.numpy(), ".", ms=3, color="tab:blue", label="return")
        window = max(1, cfg.episodes // 20)
        smooth = torch.nn.functional.avg_pool1d(r[None, None], window, 1).flatten()
        ax.plot(torch.arange(len(smooth)) + window // 2, smooth.numpy(), color="tab:blue", lw=1.5)
        ax.set_ylabel(f"{name}\nreturn")
        twin = ax.twinx()
        twin.plot(eps_curves[name].numpy(), color="tab:red", label="epsilon")
        twin.set_ylabel("epsilon", color="tab:red")
        twin.set_ylim(0, max(cfg.eps_init, 0.01) * 1.1)
    axes[-1].set_xlabel("episode")
    fig.suptitle(f"Epsilon schedules around {cfg.base} on {cfg.env_id}")
    save_figure(fig, run.dir / "returns_and_epsilon.png")

    summary = {"env_id": cfg.env_id, "base": cfg.base, "schedules": table, "comparisons": comparisons}
    write_json(run.dir / "summary.json", summary)
    print(f"{'schedule':<12} {'mean eps':>8} {'mean return':>12} {'95% CI':>18} {'2nd half mean':>14}")
    for name, t in table.items():
        a = t["all"]
        print(
            f"{name:<12} {t['mean_epsilon']:>8.3f} {a['mean']:>12.1f} [{a['ci_low']:>7.1f}, {a['ci_high']:>7.1f}] "
            f"{t['second_half']['mean']:>14.1f}"
        )
    for c in comparisons:
        print(
            f"{c['a']} vs constant: paired difference {c['paired_difference']:+.1f} "
            f"[{c['paired_ci_low']:+.1f}, {c['paired_ci_high']:+.1f}], Holm p {c['p_holm']:.2g}, "
            f"d {c['cohens_d']:.2f}, "
            f"P(better) {c['prob_improvement']:.2f}"
        )
    print(f"run directory: {run.dir}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
