"""What the policy comparison reports: the success rule, the lecture's figures judged, the printed tables and the
figures (``recipes/policy_comparison.py`` evaluates the policies and compares them)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from pipeline.envs import reward_threshold, time_limit
from pipeline.modules.policy_set import EPSILONS, bases_for
from pipeline.run.rundir import save_figure, write_json

# the lecture's "Performance Benchmarks" (CartPole-v1): mean, its +-, success rate
LECTURE = {
    "random": (22, 18, 0.0),
    "angle_velocity": (480, 45, 0.85),
    "egreedy_angle_velocity_0.1": (430, 60, 0.75),
    "egreedy_angle_velocity_0.2": (350, 80, 0.60),
}


def success_rule(env_id: str) -> tuple[float, str]:
    """CartPole: reaching the time limit; MountainCar/Acrobot: the env's reward threshold."""
    if env_id.startswith("CartPole"):
        limit = time_limit(env_id)
        return float(limit), f"return {limit} (the time limit; the registered threshold is {reward_threshold(env_id)})"
    thr = reward_threshold(env_id)
    return float(thr), f"return >= {thr} (the env's registered reward threshold)"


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


def report(s: dict, returns: dict, reference: str, run_dir: Path) -> None:
    """Draw the figures, write ``summary.json`` (``s``) and print the tables: each policy beside the lecture's
    figure, the lecture's figures judged, the comparisons with ``reference``."""
    plot_distributions(returns, run_dir / "return_distributions.png", s["env_id"])
    plot_epsilon(s["policies"], s["env_id"], run_dir / "return_vs_epsilon.png")
    write_json(run_dir / "summary.json", s)
    print(f"{s['env_id']}: {s['episodes']} episodes per policy, same seeds; success = {s['success']}")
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
    print(f"run directory: {run_dir}")


def plot_distributions(returns: dict, path: Path, env_id: str) -> None:
    fig, ax = plt.subplots(figsize=(max(8, len(returns) * 0.6), 5))
    ax.boxplot([r.numpy() for r in returns.values()], tick_labels=list(returns), showmeans=True)
    ax.set_ylabel("episode return")
    ax.set_title(f"Return distributions on {env_id}")
    plt.setp(ax.get_xticklabels(), rotation=60, ha="right")
    save_figure(fig, path)


def plot_epsilon(table: dict, env_id: str, path: Path) -> None:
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
