"""The coursework report's numbers and claims, judged against the summaries of the runs that reproduce them.

Each function takes the ``summary.json`` contents of the recipes that ``recipes/reproduce.py coursework`` ran and
returns claim entries (:func:`pipeline.analysis.claims.claim`). The report's own numbers live here as data (the
maze's Fig 2.1 / 2.2 in :data:`pipeline.algos.tabular.REPORT_FIGURES`, Fig 9 in ``recipes/cross_eval.py``'s
here, :data:`FIG9`).

    >>> FIG5[0]["mean_reward"], FIG5[0]["num_envs"]
    (140.426, 24)
"""

from __future__ import annotations

from pipeline.reproduction.coursework.a2c import cross_claims, optimizer_claims, sweep_claims, variance_growth_claim
from pipeline.reproduction.coursework.figures import FIG5, FIG9, SEED_RANGE, fig9_table
from pipeline.reproduction.coursework.maze import maze_claims

__all__ = [
    "FIG5",
    "FIG9",
    "SEED_RANGE",
    "cross_claims",
    "fig9_table",
    "maze_claims",
    "optimizer_claims",
    "sweep_claims",
    "variance_growth_claim",
]
