"""The lecture's figures as data, and the spread claims they share."""

from __future__ import annotations

import numpy as np
from scipy.stats import bootstrap

from pipeline.analysis.claims import claim

HEURISTIC, RANDOM = "angle_velocity", "random"
EPS = "egreedy_angle_velocity_{}"
# "Performance Benchmarks": policy -> (mean, its +-, success rate)
BENCHMARKS = {
    RANDOM: (22, 18, 0.0),
    HEURISTIC: (480, 45, 0.85),
    EPS.format(0.1): (430, 60, 0.75),
    EPS.format(0.2): (350, 80, 0.60),
}
# exp04's "Expected Ranking" and exp02's "Expected Results": policy -> (mean, its +-)
EXP04 = {HEURISTIC: (480, 50), EPS.format(0.2): (380, 70), RANDOM: (22, 20)}


def geometric_at_most(k: int, mean: float) -> float:
    """P(L <= k) for a geometric length (support 1, 2, ...) of the given mean."""
    return round(1 - (1 - 1 / mean) ** k, 4)


def paired_ci(a: list[float], b: list[float], seed: int, statistic: str = "mean") -> list[float]:
    """95% percentile-bootstrap interval of ``statistic(a) - statistic(b)`` over episodes paired by start (episode
    i of every policy starts from seed i)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(set(x.tolist()) | set(y.tolist())) < 2:
        d = float(getattr(np, statistic)(x) - getattr(np, statistic)(y))
        return [d, d]

    def diff(u, v, axis):
        f = getattr(np, statistic)
        return f(u, axis=axis) - f(v, axis=axis)

    r = bootstrap((x, y), diff, paired=True, n_resamples=2000, method="percentile", random_state=seed)
    return [float(r.confidence_interval.low), float(r.confidence_interval.high)]


def _std_ci(returns: list[float], seed: int) -> list[float]:
    if len(set(returns)) < 2:
        return [0.0, 0.0]
    r = bootstrap(
        (returns,), lambda x, axis: x.std(axis, ddof=1), n_resamples=2000, method="percentile", random_state=seed
    )
    return [float(r.confidence_interval.low), float(r.confidence_interval.high)]


def spread_claims(id, where, text, doc_mean, doc_pm, entry: dict, seed) -> list[dict]:
    """The lecture's "mean +- x" against one policy's row of ``policy_comparison``'s summary (its mean's interval
    is the recipe's own, TorchRL's ``bootstrap_estimate``; the standard deviation's is bootstrapped here)."""
    n = len(entry["returns"])
    return [
        claim(
            f"{id}-mean",
            where,
            f"{text}: mean {doc_mean}",
            doc_mean,
            entry["mean"],
            "within",
            [entry["ci_low"], entry["ci_high"]],
            why=f"95% bootstrap interval of the mean over {n} episodes",
            n=n,
        ),
        claim(
            f"{id}-spread",
            where,
            f"{text}: +- {doc_pm} (read as the episodes' standard deviation)",
            doc_pm,
            entry["std"],
            "within",
            _std_ci(entry["returns"], seed),
            why=f"95% bootstrap interval of the standard deviation over {n} episodes",
            n=n,
        ),
    ]


def notes(policies: dict[str, dict], episodes: str) -> str:
    """The page's notes: every policy's returns (``policy_comparison``'s ``policies``) and the figures."""
    rows = [
        f"| {n} | {t['mean']:.1f} | {t['std']:.1f} | [{t['ci_low']:.1f}, {t['ci_high']:.1f}] | "
        f"{t['success_rate']:.0%} |"
        for n, t in policies.items()
    ]
    return "\n".join(
        [
            "## The policies",
            "",
            f"{episodes} episodes per policy on CartPole-v1, every policy on the same starts (episode i from seed i).",
            "",
            "| policy | mean | std | 95% CI of the mean | success |",
            "|---|---|---|---|---|",
            *rows,
            "",
            "![returns](lecture_return_distributions.png)",
            "",
            "![epsilon](lecture_return_vs_epsilon.png)",
        ]
    )
