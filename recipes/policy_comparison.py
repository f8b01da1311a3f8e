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
import matplotlib.pyplot as plt

from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.stats import adjust, compare, episodes_needed, summarize
from pipeline.envs import reward_threshold, time_limit
from pipeline.modules.policy_set import EPSILONS, bases_for, policy_set
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import save_figure, write_json

# the lecture's "Performance Benchmarks" (CartPole-v1): mean, its +-, success rate
LECTURE = {
    "random": (22, 18, 0.0),
    "angle_velocity": (480, 45, 0.85),
    "egreedy_angle_velocity_0.1": (430, 60, 0.75),
    "egreedy_angle_velocity_0.2": (350, 80, 0.60),
}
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


def success_rule(env_id: str) -> tuple[float, str]:
    """CartPole: reaching the time limit; MountainCar/Acrobot: the env's reward threshold."""
    if env_id.startswith("CartPole"):
        limit = time_limit(env_id)
        return float(limit), f"return {limit} (the time limit; the registered threshold is {reward_threshold(env_id)})"
    thr = reward_threshold(env_id)
    return float(thr), f"return >= {thr} (the env's registered reward threshold)"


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

    plot_distributions(returns, run.dir / "return_distributions.png", cfg.env_id)
    plot_epsilon(table, cfg.env_id, run.dir / "return_vs_epsilon.png")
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
    write_json(run.dir / "summary.json", summary)
    report(cfg, summary, reference)
    print(f"run directory: {run.dir}")
    return summary


def lecture_check(table: dict, episodes: int) -> dict:
    """Judge each lecture figure by tests that can fail with 100 episodes.

    The lecture's "mean ± x" gives an episode spread, not an uncertainty of the mean, so "the measured mean
    within ± x" passes nearly anything. Here the mean is reproduced when the lecture's mean lies inside the
    measured 95% bootstrap interval of the mean (``miss``: by how much it lies outside); the spread when the
    measured std is within a factor 2 of the lecture's ± (a std of 0 is not "45"); the success rate when the
    lecture's rate lies inside the measured rate's 95% Wilson interval. A figure is reproduced when all three are.
    """
    from scipy.stats import binomtest

    out = {}
    for name, (mean, pm, success) in LECTURE.items():
        if name not in table:
            continue
        got = table[name]
        miss = max(got["ci_low"] - mean, mean - got["ci_high"], 0.0)
        wins = round(got["success_rate"] * episodes)
        rate_ci = binomtest(wins, episodes).proportion_ci(0.95, method="wilson")
        checks = {
            "mean": miss == 0.0,
            "spread": pm / 2 <= got["std"] <= 2 * pm,
            "success": bool(rate_ci.low <= success <= rate_ci.high),
        }
        out[name] = {
            "lecture_mean": mean,
            "lecture_pm": pm,
            "lecture_success": success,
            "measured_mean": got["mean"],
            "measured_ci": [got["ci_low"], got["ci_high"]],
            "measured_std": got["std"],
            "measured_success": got["success_rate"],
            "success_ci": [float(rate_ci.low), float(rate_ci.high)],
            "mean_miss": miss,
            "checks": checks,
            "reproduced": all(checks.values()),
        }
    return out


def lecture_line(name: str, fig: dict) -> str:
    """One sentence per lecture figure: which checks fail and by how much."""
    if fig["reproduced"]:
        return (
            f"  {name}: reproduced (lecture mean {fig['lecture_mean']} inside [{fig['measured_ci'][0]:.1f}, "
            f"{fig['measured_ci'][1]:.1f}], spread and success rate consistent)"
        )
    parts = []
    if not fig["checks"]["mean"]:
        parts.append(
            f"the lecture's mean {fig['lecture_mean']} lies {fig['mean_miss']:.1f} outside the measured 95% "
            f"interval of the mean [{fig['measured_ci'][0]:.1f}, {fig['measured_ci'][1]:.1f}]"
        )
    if not fig["checks"]["spread"]:
        parts.append(f"the std {fig['measured_std']:.1f} is not within a factor 2 of its ± {fig['lecture_pm']}")
    if not fig["checks"]["success"]:
        parts.append(
            f"its success rate {fig['lecture_success']:.0%} lies outside the measured "
            f"[{fig['success_ci'][0]:.1%}, {fig['success_ci'][1]:.1%}] (Wilson, 95%)"
        )
    return f"  {name}: NOT reproduced: " + "; ".join(parts)


def report(cfg: Config, s: dict, reference: str) -> None:
    print(f"{cfg.env_id}: {cfg.episodes} episodes per policy, same seeds; success = {s['success']}")
    print(f"evaluation: {s['eval_seconds']:.1f} s, {s['episodes_per_second']:,.0f} episodes/s\n")
    print(f"{'policy':<30} {'mean ± std':>16} {'95% CI (mean)':>18} {'IQM':>7} {'success':>8}   lecture")
    for name, t in s["policies"].items():
        lec = ""
        if s["lecture"] and name in s["lecture"]:
            fig = s["lecture"][name]
            verdict = "reproduced" if fig["reproduced"] else "NOT reproduced"
            lec = f"{fig['lecture_mean']} ± {fig['lecture_pm']}, {fig['lecture_success']:.0%}: {verdict}"
        print(
            f"{name:<30} {t['mean']:>8.1f} ± {t['std']:>5.1f} [{t['ci_low']:>7.1f}, {t['ci_high']:>7.1f}] "
            f"{t['iqm']:>7.1f} {t['success_rate']:>8.0%}   {lec}"
        )
    if s["lecture"]:
        print("\nthe lecture's figures, judged by the 95% interval of the mean, the spread and the success rate:")
        for n, fig in s["lecture"].items():
            print(lecture_line(n, fig))
    print(f"\nagainst {reference} (Welch p adjusted by Holm and Bonferroni over {len(s['comparisons'])} comparisons)")
    print(f"{'policy':<30} {'diff':>8} {'p Holm':>9} {'p Bonf':>9} {'d':>7} {'P(ref better)':>13} {'n for power':>11}")
    for c in s["comparisons"]:
        n = s["power"][f"{c['a']} vs {c['b']}"]
        print(
            f"{c['b']:<30} {c['mean_difference']:>8.1f} {c['p_holm']:>9.2g} {c['p_bonferroni']:>9.2g} "
            f"{c['cohens_d']:>7.2f} {c['prob_improvement']:>13.2f} {str(n) if n else 'never':>11}"
        )


def plot_distributions(returns: dict, path, env_id: str) -> None:
    fig, ax = plt.subplots(figsize=(max(8, len(returns) * 0.6), 5))
    ax.boxplot([r.numpy() for r in returns.values()], tick_labels=list(returns), showmeans=True)
    ax.set_ylabel("episode return")
    ax.set_title(f"Return distributions on {env_id}")
    plt.setp(ax.get_xticklabels(), rotation=60, ha="right")
    save_figure(fig, path)


def plot_epsilon(table: dict, env_id: str, path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for base in bases_for(env_id)[1]:
        names = [f"egreedy_{base}_{e}" for e in EPSILONS if f"egreedy_{base}_{e}" in table]
        if len(names) < 2:
            continue
        means = [table[n]["mean"] for n in names]
        err = [
            [table[n]["mean"] - table[n]["ci_low"] for n in names],
            [table[n]["ci_high"] - table[n]["mean"] for n in names],
        ]
        ax.errorbar([float(n.rsplit("_", 1)[1]) for n in names], means, yerr=err, marker="o", capsize=3, label=base)
    ax.set(xlabel="epsilon", ylabel="mean return (95% bootstrap CI)", title=f"Epsilon-greedy on {env_id}")
    ax.legend()
    save_figure(fig, path)


if __name__ == "__main__":
    run_cli(Config, main)
