"""Tabular TD learning on the slippery QMaze (or a gymnasium toy-text env), judged by the exact optimum.

    python recipes/qmaze_tabular.py                          # size 40: a policy that reaches the exit, ~shortest
    python recipes/qmaze_tabular.py --sizes 15 40 100
    python recipes/qmaze_tabular.py --preset coursework      # the coursework report's setting (gamma 0.9), explained
    python recipes/qmaze_tabular.py --env-id FrozenLake-v1
    python recipes/qmaze_tabular.py --planning 0 --init 0    # plain Q-learning; --rule sarsa / double_q, --bonus 1

The learners, engines and scoring live in :mod:`pipeline.algos.tabular`; a notebook calls
``tabular.train(tabular.Config(...))`` to get the same summary.
"""

from __future__ import annotations

from pipeline.algos import tabular
from pipeline.run.cli import run_cli

Config = tabular.Config


def main(cfg: Config) -> dict:
    # Train every size against its exact optimum, write the run directory
    summary = tabular.train(cfg)
    # Report
    print(tabular.report(summary))
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
