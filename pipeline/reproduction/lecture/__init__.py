"""The lecture's numbers and claims, judged against the summaries of the recipes that reproduce them.

The inputs are the ``summary.json`` contents of ``check_setup`` (exp01 / exp09), ``rl_basics`` (exp02, the random
policy), ``returns_discounting`` (exp03) and ``policy_comparison`` (exp04 / exp06 / exp08 and the "Performance
Benchmarks" table), the last one run twice from the same seed (the reproducibility criterion).

    >>> geometric_at_most(8, 22.0)
    0.3108
"""

from __future__ import annotations

from pipeline.reproduction.lecture.basics import random_policy_claims, returns_claims, setup_claims
from pipeline.reproduction.lecture.comparison import comparison_claims
from pipeline.reproduction.lecture.figures import BENCHMARKS, EPS, EXP04, HEURISTIC, RANDOM, geometric_at_most, notes
from pipeline.reproduction.lecture.rows import fact_claims

__all__ = [
    "BENCHMARKS",
    "EPS",
    "EXP04",
    "HEURISTIC",
    "RANDOM",
    "comparison_claims",
    "fact_claims",
    "geometric_at_most",
    "notes",
    "random_policy_claims",
    "returns_claims",
    "setup_claims",
]
