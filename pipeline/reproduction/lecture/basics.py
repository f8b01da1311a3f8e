"""The lecture's claims on the setup (exp01 / exp09), the returns (exp03) and the random policy (exp02)."""

from __future__ import annotations

import itertools

import numpy as np
import torch
from scipy.stats import binomtest, bootstrap

from pipeline.analysis.claims import claim, mean_interval
from pipeline.reproduction.lecture.figures import geometric_at_most


def setup_claims(check: dict) -> list[dict]:
    return [
        claim(
            "exp01-passed",
            "exp01 / exp09",
            "ALL TESTS PASSED: environment, API, seeding, device",
            1,
            1 if check["passed"] else 0,
            "check",
            [1, 1],
            why=f"check_setup's {len(check['checks'])} checks all pass: a check of our setup, not a measurement",
            n=1,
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
            "exact",
            [4.095 - 5e-4, 4.095 + 5e-4],
            why="a deterministic sum: ours within the lecture's 3 decimals",
            n=1,
        ),
        claim(
            "exp03-0.99",
            "Return Calculation",
            "five rewards of 1, gamma 0.99: G_0 = 4.901",
            4.901,
            five["0.99"],
            "exact",
            [4.901 - 5e-4, 4.901 + 5e-4],
            why="a deterministic sum: ours within the lecture's 3 decimals",
            n=1,
        ),
        claim(
            "exp03-recursion",
            "exp03",
            "G_t = r_t+1 + gamma G_t+1 on real episodes",
            1e-5,
            max(disc["recursion_max_error"].values()),
            "exact",
            [0.0, 1e-5],
            why="the largest error of the recursion over every gamma and step, at most 1e-5",
            n=1,
        ),
        claim(
            "exp03-higher-gamma",
            "exp03",
            "higher gamma, higher returns for the same episode",
            0.0,
            rising,
            "exact",
            [0.0, None],
            why=f"the smallest rise of G_0 from one gamma to the next ({gammas}) must be >= 0 (the same episodes)",
            n=1,
        ),
    ]


def _wilson(k: int, n: int) -> list[float]:
    ci = binomtest(k, n).proportion_ci(0.95, method="wilson")
    return [float(ci.low), float(ci.high)]


def random_policy_claims(basics: dict) -> list[dict]:
    lengths, n = basics["lengths"], len(basics["lengths"])
    short = sum(x <= 8 for x in lengths)
    ci = binomtest(short, n).proportion_ci(0.95, method="wilson")
    p95 = float(torch.tensor(basics["returns"]).quantile(0.95))
    p95_ci = bootstrap(
        (basics["returns"],),
        lambda r, axis: np.quantile(r, 0.95, axis=axis),
        n_resamples=2000,
        method="percentile",
        random_state=0,
    ).confidence_interval
    trunc, term = round(basics["truncated_fraction"] * n), round(basics["terminated_fraction"] * n)
    return [
        claim(
            "rand-length",
            "Understanding Random Policy Results",
            "expected length ~20-25 steps on CartPole",
            [20, 25],
            basics["mean_length"],
            "in_range",
            mean_interval(lengths),
            why=f"the t 95% interval of the mean length of {n} random episodes must lie in 20-25",
            n=n,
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
            n=n,
        ),
        claim(
            "rand-rare-500",
            "Understanding Random Policy Results",
            "rarely reaches 500-step truncation",
            0.01,
            basics["truncated_fraction"],
            "at_most",
            _wilson(trunc, n),
            why=f"the 95% Wilson interval of the share of truncated episodes (of {n}) must lie under 1%",
            n=n,
        ),
        claim(
            "rand-falls",
            "Understanding Random Policy Results",
            "most episodes terminate due to the pole falling",
            0.5,
            basics["terminated_fraction"],
            "at_least",
            _wilson(term, n),
            why=f"the 95% Wilson interval of the share of terminated episodes (of {n}) must lie above half",
            n=n,
        ),
        claim(
            "rand-ceiling",
            "Understanding Random Policy Results",
            "performance ceiling around ~30 reward",
            [24, 36],
            p95,
            "in_range",
            [float(p95_ci.low), float(p95_ci.high)],
            why=f"the 95th percentile of {n} returns (its 95% bootstrap interval) within 30 +- 20%",
            n=n,
        ),
    ]
