"""The lecture's policy comparison claims (exp04 / exp06 / exp08 and its Performance Benchmarks)."""

from __future__ import annotations

import math

from scipy.stats import binomtest

from pipeline.analysis.claims import claim
from pipeline.reproduction.lecture.figures import (
    BENCHMARKS,
    EPS,
    EXP04,
    HEURISTIC,
    RANDOM,
    paired_ci,
    spread_claims,
)


def _diff(p: dict, a: str, b: str, seed: int, statistic: str = "mean") -> list[float]:
    return paired_ci(p[a]["returns"], p[b]["returns"], seed, statistic)


def _wilson(k: int, n: int) -> list[float]:
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return [float(ci.low), float(ci.high)]


def comparison_claims(comp: dict, again: dict, seed: int) -> list[dict]:
    """exp02 / exp04 / the benchmarks table / the success criteria, from one ``policy_comparison`` run (and a second
    from the same seed, for reproducibility)."""
    p = comp["policies"]
    mean = {name: t["mean"] for name, t in p.items()}
    out = spread_claims("exp02-random", "exp02", "random policy gets 22 +- 20", 22, 20, p[RANDOM], seed)
    for name, (m, pm) in EXP04.items():
        if name != RANDOM:
            out += spread_claims(f"exp04-{name}", "exp04 expected ranking", f"{name} {m} +- {pm}", m, pm, p[name], seed)
    n = len(p[RANDOM]["returns"])
    gaps = [(HEURISTIC, EPS.format(0.2)), (EPS.format(0.2), RANDOM)]
    a, b = min(gaps, key=lambda g: mean[g[0]] - mean[g[1]])
    out.append(
        claim(
            "exp04-ranking",
            "exp04 expected ranking",
            "heuristic > epsilon 0.2 > random",
            +1,
            mean[a] - mean[b],
            "direction",
            _diff(p, a, b, seed),
            why=f"the smaller gap of the ranking ({a} minus {b}): its paired 95% bootstrap interval over {n} "
            "episodes must lie above 0",
            n=n,
        )
    )
    best_small = max((EPS.format(0.05), EPS.format(0.1)), key=lambda e: mean[e])
    out.append(
        claim(
            "exp04-small-helps",
            "exp04 key finding",
            "small exploration helps in noisy environments",
            +1,
            mean[best_small] - mean[EPS.format(0.0)],
            "untestable",
            why=f"CartPole-v1 is not noisy (deterministic from its start) and epsilon 0 already averages "
            f"{mean[EPS.format(0.0)]:.1f} of the 500 cap here, so no test on it can show exploration helping; "
            "shown: the better of epsilon 0.05 and 0.1 minus epsilon 0",
            n=n,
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
                n=n,
            )
        )
    eps = [EPS.format(e) for e in (0.0, 0.05, 0.1, 0.2, 0.4)]
    ci = {name: [t["ci_low"], t["ci_high"]] for name, t in p.items()}
    heur = p[HEURISTIC]
    k500 = round(heur["success_rate"] * n)
    best_other = max(eps[1:], key=lambda e: mean[e])
    of_mean = f"the 95% bootstrap interval of the mean over {n} episodes"
    out += [
        claim("crit-random", "Success Criteria", "random: 15-30 average return", [15, 30], mean[RANDOM],
              "in_range", ci[RANDOM], why=f"{of_mean} must lie in 15-30", n=n),
        claim("crit-heuristic", "Success Criteria", "heuristic: > 400 average return", 400, mean[HEURISTIC],
              "at_least", ci[HEURISTIC], why=f"{of_mean} must lie above 400", n=n),
        *[
            claim(f"crit-eps-{e}", "Success Criteria", f"epsilon-greedy {e} between random and heuristic",
                  [mean[RANDOM], mean[HEURISTIC]], mean[EPS.format(e)], "in_range", ci[EPS.format(e)],
                  why=f"{of_mean} must lie between the measured random and heuristic means", n=n)
            for e in (0.1, 0.2)
        ],
        claim("crit-repro", "Success Criteria", "reproducibility: < 1% variation across runs (same seed)", 0.01,
              max(abs(again["policies"][k]["mean"] - mean[k]) / max(abs(mean[k]), 1e-9) for k in mean), "check",
              [0.0, 0.01], why="a determinism check: the largest relative difference of a policy's mean between two "
              "runs from the same seed; not a statistic over seeds", n=1),
        claim("heur-range", "Understanding Heuristic Policy Results", "much better than random: 400-500 reward",
              [400, 500], mean[HEURISTIC], "in_range", ci[HEURISTIC], why=f"{of_mean} must lie in 400-500", n=n),
        claim("heur-500", "Understanding Heuristic Policy Results", "often reaches 500-step truncation", 0.5,
              heur["success_rate"], "at_least", _wilson(k500, n),
              why=f"the 95% Wilson interval of its share of {n} episodes at 500 must lie above half", n=n),
        claim("heur-variability", "Understanding Heuristic Policy Results", "lower variability than random", +1,
              p[RANDOM]["std"] - heur["std"], "direction", _diff(p, RANDOM, HEURISTIC, seed, "std"),
              why=f"random's standard deviation minus the heuristic's: its paired 95% bootstrap interval over {n} "
              "episodes", n=n),
        claim("eps-0-best", "epsilon-Greedy Trade-offs", "epsilon = 0: highest average performance", +1,
              mean[eps[0]] - mean[best_other], "direction", _diff(p, eps[0], best_other, seed),
              why=f"epsilon 0's mean minus the best other epsilon's ({best_other}): its paired 95% bootstrap "
              f"interval over {n} episodes", n=n),
        claim("eps-0.4-hurts", "epsilon-Greedy Trade-offs", "epsilon > 0.2: too much exploration hurts", +1,
              mean[eps[3]] - mean[eps[4]], "direction", _diff(p, eps[3], eps[4], seed),
              why=f"epsilon 0.2's mean minus epsilon 0.4's: its paired 95% bootstrap interval over {n} episodes",
              n=n),
    ]  # fmt: skip
    return [e for e in out if not (isinstance(e["measured"], float) and math.isnan(e["measured"]))]
