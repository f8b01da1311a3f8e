"""REINFORCE with a linear softmax policy on CartPole-v1 (the lecture's bonus homework), with and without a
learned baseline, over seeds: env -> Collector (complete episodes) -> ReinforceLoss -> Adam -> logger.

    python recipes/reinforce_linear.py                      # both variants, 3 seeds each, the 100-play tests
    python recipes/reinforce_linear.py --baseline with --seeds 1
    python recipes/reinforce_linear.py --env-id Acrobot-v1

The algorithm lives in :mod:`pipeline.algos.reinforce`; a notebook runs the same with
``reinforce.train(reinforce.Config(...))``.
"""

from __future__ import annotations

from pipeline.algos import reinforce
from pipeline.run.cli import run_cli

Config = reinforce.Config


def main(cfg: Config) -> dict:
    # Train every variant on every seed, test each model with 100 greedy plays, plot the bands
    result = reinforce.train(cfg)
    # Report
    print(reinforce.report(result.summary, result.run_dir))
    return result.summary


if __name__ == "__main__":
    run_cli(Config, main)
