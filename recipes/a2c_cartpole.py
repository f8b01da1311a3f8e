"""A2C on CartPole through TorchRL's pieces: env -> Collector -> GAE -> A2CLoss -> optimiser -> logger.

    python recipes/a2c_cartpole.py                       # CartPole-v1, solves it and prints the 100-play test
    python recipes/a2c_cartpole.py --env-id Acrobot-v1
    python recipes/a2c_cartpole.py --env-id Pendulum-v1     # continuous actions, with Pendulum's own defaults
    python recipes/a2c_cartpole.py --resume runs/a2c_cartpole/<stamp>

The algorithm lives in :mod:`pipeline.algos.a2c` (``build`` the pieces, ``update`` one step,
``train`` the whole run), so a notebook runs the same thing with ``a2c.train(a2c.Config(...))``.
"""

from __future__ import annotations

from pipeline.algos import a2c
from pipeline.run.cli import flag_value, run_cli

Config = a2c.Config


def main(cfg: Config) -> dict:
    # Train (or resume), test the last and the best model, write the run directory
    result = a2c.train(cfg)
    # Report
    print(a2c.report(result.summary, result.run_dir))
    return result.summary


def defaults(argv) -> Config:
    # the env id's own defaults (a2c.ENV_DEFAULTS: Pendulum-v1's differ from CartPole's)
    return a2c.config_for(flag_value(argv, "--env-id", "--env_id") or Config.env_id)


if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
