"""The lecture's policy comparison claims (exp04 / exp06 / exp08 and its Performance Benchmarks)."""

from __future__ import annotations

import math

from scipy.stats import binomtest

from pipeline.analysis.claims import claim
from pipeline.reproduction.lecture.figures import BENCHMARKS, EPS, EXP04, HEURISTIC, RANDOM, spread_claims


def comparison_claims(comp: dict, again: dict, seed: int) -> list[dict]:
    """exp02 / exp04 / the benchmarks table / the success criteria, from one ``policy_comparison`` run (and a second
    from the same seed, for reproducibility)."""
    p = comp["policies"]
    mean = {name: t["mean"] for name, t in p.items()}
    out = spread_claims("exp02-random", "exp02", "random policy gets 22 +- 20", 22, 20, p[RANDOM], seed)
    for name, (m, pm) in EXP04.items():
        if name != RANDOM:
            out += spread_claims(f"exp04-{name}", "exp04 expected ranking", f"{name} {m} +- {pm}", m, pm, p[name], seed)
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
        out += spread_claims(f"bench-{name}", "Performance Benchmarks", name, m, pm, p[name], seed)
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
