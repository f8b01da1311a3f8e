"""The lecture's numbers and claims, judged against the summaries of the recipes that reproduce them.

The inputs are the ``summary.json`` contents of ``check_setup`` (exp01 / exp09), ``rl_basics`` (exp02, the random
policy), ``returns_discounting`` (exp03) and ``policy_comparison`` (exp04 / exp06 / exp08 and the "Performance
Benchmarks" table), the last one run twice from the same seed (the reproducibility criterion).

    >>> geometric_at_most(8, 22.0)
    0.3108
"""

from __future__ import annotations

import itertools
import math

import torch
from scipy.stats import binomtest, bootstrap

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


def _std_ci(returns: list[float], seed: int) -> list[float]:
    if len(set(returns)) < 2:
        return [0.0, 0.0]
    r = bootstrap(
        (returns,), lambda x, axis: x.std(axis, ddof=1), n_resamples=2000, method="percentile", random_state=seed
    )
    return [float(r.confidence_interval.low), float(r.confidence_interval.high)]


def _spread(id, where, text, doc_mean, doc_pm, entry: dict, seed) -> list[dict]:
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
        ),
    ]


def setup_claims(check: dict) -> list[dict]:
    return [
        claim(
            "exp01-passed",
            "exp01 / exp09",
            "ALL TESTS PASSED: environment, API, seeding, device",
            1,
            1 if check["passed"] else 0,
            "at_least",
            why=f"check_setup's {len(check['checks'])} checks all pass",
        )
    ]


def returns_claims(disc: dict) -> list[dict]:
    five = disc["lecture_five_ones"]
    g0 = disc["g0_by_gamma"]
    gammas = sorted(float(g) for g in g0)
    ordered = [g0[str(g) if str(g) in g0 else repr(g)] for g in gammas]
    rising = min(b - a for a, b in itertools.pairwise(ordered))
    return [
        claim(
            "exp03-0.9",
            "Return Calculation",
            "five rewards of 1, gamma 0.9: G_0 = 4.095",
            4.095,
            five["0.9"],
            "within",
            [five["0.9"] - 5e-4, five["0.9"] + 5e-4],
            why="ours to the lecture's 3 decimals",
        ),
        claim(
            "exp03-0.99",
            "Return Calculation",
            "five rewards of 1, gamma 0.99: G_0 = 4.901",
            4.901,
            five["0.99"],
            "within",
            [five["0.99"] - 5e-4, five["0.99"] + 5e-4],
            why="ours to the lecture's 3 decimals",
        ),
        claim(
            "exp03-recursion",
            "exp03",
            "G_t = r_t+1 + gamma G_t+1 on real episodes",
            1e-5,
            max(disc["recursion_max_error"].values()),
            "at_most",
            why="the largest error of the recursion over every gamma and step",
        ),
        claim(
            "exp03-higher-gamma",
            "exp03",
            "higher gamma, higher returns for the same episode",
            0.0,
            rising,
            "at_least",
            why=f"the smallest rise of G_0 from one gamma to the next ({gammas}) must be >= 0",
        ),
    ]


def random_policy_claims(basics: dict) -> list[dict]:
    lengths, n = basics["lengths"], len(basics["lengths"])
    short = sum(x <= 8 for x in lengths)
    ci = binomtest(short, n).proportion_ci(0.95, method="wilson")
    p95 = float(torch.tensor(basics["returns"]).quantile(0.95))
    return [
        claim(
            "rand-length",
            "Understanding Random Policy Results",
            "expected length ~20-25 steps on CartPole",
            None,
            basics["mean_length"],
            "in_range",
            [20, 25],
            why=f"mean length of {n} random episodes",
        ),
        claim(
            "rand-geometric",
            "Understanding Random Policy Results",
            "episode length follows a geometric distribution",
            geometric_at_most(8, basics["mean_length"]),
            short / n,
            "within",
            [float(ci.low), float(ci.high)],
            why="a geometric length of the measured mean puts this share of episodes at <= 8 steps; the measured "
            f"share's 95% Wilson interval over {n} episodes must hold it",
        ),
        claim(
            "rand-rare-500",
            "Understanding Random Policy Results",
            "rarely reaches 500-step truncation",
            0.01,
            basics["truncated_fraction"],
            "at_most",
            why="the share of truncated episodes, at most 1%",
        ),
        claim(
            "rand-falls",
            "Understanding Random Policy Results",
            "most episodes terminate due to the pole falling",
            0.5,
            basics["terminated_fraction"],
            "at_least",
            why="the share of terminated episodes, at least half",
        ),
        claim(
            "rand-ceiling",
            "Understanding Random Policy Results",
            "performance ceiling around ~30 reward",
            None,
            p95,
            "in_range",
            [24, 36],
            why="the 95th percentile of the returns within 30 +- 20%",
        ),
    ]


def comparison_claims(comp: dict, again: dict, seed: int) -> list[dict]:
    """exp02 / exp04 / the benchmarks table / the success criteria, from one ``policy_comparison`` run (and a second
    from the same seed, for reproducibility)."""
    p = comp["policies"]
    mean = {name: t["mean"] for name, t in p.items()}
    out = _spread("exp02-random", "exp02", "random policy gets 22 +- 20", 22, 20, p[RANDOM], seed)
    for name, (m, pm) in EXP04.items():
        if name != RANDOM:
            out += _spread(f"exp04-{name}", "exp04 expected ranking", f"{name} {m} +- {pm}", m, pm, p[name], seed)
    ranking = min(mean[HEURISTIC] - mean[EPS.format(0.2)], mean[EPS.format(0.2)] - mean[RANDOM])
    out.append(
        claim(
            "exp04-ranking",
            "exp04 expected ranking",
            "heuristic > epsilon 0.2 > random",
            0.0,
            ranking,
            "at_least",
            why="the smaller of the two gaps between neighbours in the ranking must be > 0",
        )
    )
    small = max(mean[EPS.format(0.05)], mean[EPS.format(0.1)]) - mean[EPS.format(0.0)]
    out.append(
        claim(
            "exp04-small-helps",
            "exp04 key finding",
            "small exploration helps in noisy environments",
            +1,
            small,
            "sign",
            why="the better of epsilon 0.05 and 0.1 minus epsilon 0 (CartPole-v1, common seeds) must be positive",
        )
    )
    for name, (m, pm, rate) in BENCHMARKS.items():
        n = len(p[name]["returns"])
        wins = round(p[name]["success_rate"] * n)
        ci = binomtest(wins, n).proportion_ci(0.95, method="wilson")
        out += _spread(f"bench-{name}", "Performance Benchmarks", name, m, pm, p[name], seed)
        out.append(
            claim(
                f"bench-{name}-success",
                "Performance Benchmarks",
                f"{name}: success rate {rate:.0%}",
                rate,
                p[name]["success_rate"],
                "within",
                [float(ci.low), float(ci.high)],
                why=f"95% Wilson interval of the share of {n} episodes at 500 (the time limit)",
            )
        )
    eps = [EPS.format(e) for e in (0.0, 0.05, 0.1, 0.2, 0.4)]
    out += [
        claim(
            "crit-random", "Success Criteria", "random: 15-30 average return", None, mean[RANDOM], "in_range", [15, 30]
        ),
        claim(
            "crit-heuristic", "Success Criteria", "heuristic: > 400 average return", 400, mean[HEURISTIC], "at_least"
        ),
        claim(
            "crit-eps-0.1",
            "Success Criteria",
            "epsilon-greedy 0.1 between random and heuristic",
            None,
            mean[EPS.format(0.1)],
            "in_range",
            [mean[RANDOM], mean[HEURISTIC]],
            why="between the two measured means",
        ),
        claim(
            "crit-eps-0.2",
            "Success Criteria",
            "epsilon-greedy 0.2 between random and heuristic",
            None,
            mean[EPS.format(0.2)],
            "in_range",
            [mean[RANDOM], mean[HEURISTIC]],
            why="between the two measured means",
        ),
        claim(
            "crit-repro",
            "Success Criteria",
            "reproducibility: < 1% variation across runs",
            0.01,
            max(abs(again["policies"][n]["mean"] - mean[n]) / max(abs(mean[n]), 1e-9) for n in mean),
            "at_most",
            why="the largest relative difference of a policy's mean between two runs from the same seed",
        ),
        claim(
            "heur-range",
            "Understanding Heuristic Policy Results",
            "much better than random: 400-500 reward",
            None,
            mean[HEURISTIC],
            "in_range",
            [400, 500],
        ),
        claim(
            "heur-500",
            "Understanding Heuristic Policy Results",
            "often reaches 500-step truncation",
            0.5,
            p[HEURISTIC]["success_rate"],
            "at_least",
            why="at least half of its episodes",
        ),
        claim(
            "heur-variability",
            "Understanding Heuristic Policy Results",
            "lower variability than random",
            +1,
            p[RANDOM]["std"] - p[HEURISTIC]["std"],
            "sign",
            why="random's standard deviation minus the heuristic's",
        ),
        claim(
            "eps-0-best",
            "epsilon-Greedy Trade-offs",
            "epsilon = 0: highest average performance",
            0.0,
            mean[eps[0]] - max(mean[e] for e in eps[1:]),
            "at_least",
            why="epsilon 0's mean minus the best other epsilon's",
        ),
        claim(
            "eps-0.4-hurts",
            "epsilon-Greedy Trade-offs",
            "epsilon > 0.2: too much exploration hurts",
            +1,
            mean[eps[3]] - mean[eps[4]],
            "sign",
            why="epsilon 0.2's mean minus epsilon 0.4's",
        ),
    ]
    return [e for e in out if not (isinstance(e["measured"], float) and math.isnan(e["measured"]))]
