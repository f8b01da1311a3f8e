"""The lecture's claims on the setup (exp01 / exp09), the returns (exp03) and the random policy (exp02)."""

from __future__ import annotations

import itertools

import torch
from scipy.stats import binomtest

from pipeline.analysis.claims import claim
from pipeline.reproduction.lecture.figures import geometric_at_most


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
