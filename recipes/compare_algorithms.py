"""Learning algorithms compared across training seeds, as the RL evaluation literature asks (Agarwal et
al. 2021, rliable): A2C, REINFORCE with a linear policy (with and without a baseline) and the best
heuristic on CartPole-v1, K seeds each, one frame budget.

    python recipes/compare_algorithms.py                         # 10 seeds, 200,000 frames each, on every core
    python recipes/compare_algorithms.py --seeds 3 --frames 30000
    python recipes/compare_algorithms.py --address ray://head:10001   # the runs on a Ray cluster
    python recipes/compare_algorithms.py --resume runs/compare_algorithms/<stamp>   # finish a killed study

Every learner runs the same protocol (greedy evaluation on fixed seeds every --eval-every frames, no early
stop, the 100-play test of the last model); a run's score is its test mean. The runs are independent: each is
its recipe run as a command, as a Ray task on one of the local cores (``--cpus``) or a cluster's (``--address``),
its result stored as it finishes, so that ``--resume`` reruns only the runs a killed study had not finished
(``pipeline.run.parallel``). Prints the final IQM with
bootstrap intervals, the probability of improvement of each pair, Holm-adjusted tests; writes
sample-efficiency curves (IQM over seeds with 95% bands), performance profiles, TensorBoard.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from pipeline.algos import a2c, dqn, reinforce
from pipeline.algos.comparison import across_seeds, best_heuristic, print_done, report, run_of
from pipeline.algos.protocol import success_level
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.parallel import StudyConfig, recipe_job_of, resumed, run_jobs, validate_study

ALGORITHMS = ("a2c", "reinforce", "reinforce_baseline", "heuristic", "dqn", "double_dqn")
DEFAULT = ("a2c", "reinforce", "reinforce_baseline", "heuristic")  # DQN on request: its runs take the longest
ENVS = ("CartPole-v1", "CartPole-v0", "Acrobot-v1")


@dataclass(frozen=True)
class Config(RunConfig, StudyConfig):
    """A2C, REINFORCE (with and without a baseline), DQN (on request) and the best heuristic across seeds."""

    env_id: str = "CartPole-v1"
    """CartPole-v1, CartPole-v0 or Acrobot-v1 (the envs with heuristics)."""
    algorithms: tuple[str, ...] = DEFAULT
    """Which of a2c, reinforce, reinforce_baseline, heuristic, dqn, double_dqn to compare."""
    seeds: int = 10
    """Training seeds per algorithm: seed, seed + 1, ..."""
    frames: int = 200_000
    """The one frame budget of every learner."""
    eval_every: int = 10_000
    """Greedy evaluation every this many frames: the points of the sample-efficiency curves."""
    eval_episodes: int = 20
    """Episodes per evaluation."""
    test_episodes: int = 100
    """The final test of every run's last model."""


def validate(cfg: Config) -> None:
    validate_study(cfg)
    if cfg.env_id not in ENVS:
        raise ConfigError(f"--env-id must be one of {ENVS}, got {cfg.env_id!r}")
    unknown = [a for a in cfg.algorithms if a not in ALGORITHMS]
    if unknown or len(set(cfg.algorithms)) < 2 or len(set(cfg.algorithms)) != len(cfg.algorithms):
        raise ConfigError(
            f"--algorithms must be at least two different ones of {ALGORITHMS}, got {list(cfg.algorithms)}"
        )
    if cfg.seeds < 2 or cfg.eval_every < 1 or cfg.frames < cfg.eval_every:
        raise ConfigError(
            f"--seeds must be >= 2 and --frames >= --eval-every >= 1, got {cfg.seeds}, {cfg.frames}, {cfg.eval_every}"
        )
    if cfg.eval_episodes < 1 or cfg.test_episodes < 2:
        raise ConfigError(
            f"--eval-episodes must be >= 1 and --test-episodes >= 2, got {cfg.eval_episodes}, {cfg.test_episodes}"
        )


def train_job(cfg: Config, algorithm: str, seed: int, out):
    """One learner on one seed under the shared protocol, as a job: its recipe run as a command (its chain is
    defined in its file only), the summary it writes read back."""
    common = dict(
        env_id=cfg.env_id,
        seed=seed,
        frames=cfg.frames,
        eval_every=cfg.eval_every,
        early_stop=0,
        eval_episodes=cfg.eval_episodes,
        test_episodes=cfg.test_episodes,
        progress=False,
        device=cfg.device,
    )
    key = f"{algorithm}_seed{seed}"
    if algorithm == "a2c":
        return recipe_job_of(key, "a2c_cartpole", a2c.Config(**common, out=out, overwrite=True))
    if algorithm in ("dqn", "double_dqn"):
        dcfg = dqn.Config(**common, double=algorithm == "double_dqn", out=out, overwrite=True)
        return recipe_job_of(key, dqn.RECIPE, dcfg)
    baseline = algorithm.endswith("baseline")
    rcfg = reinforce.Config(**common, seeds=1, baseline="with" if baseline else "without", out=out, overwrite=True)
    return recipe_job_of(key, "reinforce_linear", rcfg, summary=f"{reinforce.run_name(baseline, seed)}/summary.json")


def main(cfg: Config) -> dict:
    cfg = resumed(cfg, "compare_algorithms")
    validate(cfg)
    run = start_run(cfg, "compare_algorithms")
    if run.device.type == "cpu":
        torch.set_num_threads(1)
    t0 = time.perf_counter()
    points = list(range(cfg.eval_every, cfg.frames + 1, cfg.eval_every))

    # Train every learner on every seed, the runs side by side; the heuristic has no training seed (its one test,
    # K times)
    learners = [a for a in cfg.algorithms if a != "heuristic"]
    jobs = [
        train_job(cfg, a, cfg.seed + k, run.dir.resolve() / "runs" / f"{a}_seed{cfg.seed + k}")
        for a in learners
        for k in range(cfg.seeds)
    ]
    done = run_jobs(jobs, run.dir / "results", cpus=cfg.cpus, address=cfg.address, on_result=print_done)
    runs = {a: [run_of(done[f"{a}_seed{cfg.seed + k}"]) for k in range(cfg.seeds)] for a in learners}
    heuristic = None
    if "heuristic" in cfg.algorithms:
        heuristic, h = best_heuristic(cfg.env_id, cfg.eval_episodes, cfg.test_episodes)
        runs["heuristic"] = [h] * cfg.seeds
    runs = {a: runs[a] for a in cfg.algorithms}  # in the order asked for

    # Aggregate across seeds: curves, final IQM, pairs, profiles
    measured = across_seeds(runs, points, cfg.env_id, cfg.seed)
    wall = time.perf_counter() - t0

    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for a in cfg.algorithms:
        for p, y in zip(points, measured["curves"][a]["estimate"], strict=False):
            logger.log_scalar(f"eval/{a}/iqm_return", y, step=p)
        logger.log_scalar(f"test/{a}/iqm_return", measured["final"][a]["iqm"], step=cfg.frames)
    logger.experiment.close()
    summary = {
        "env_id": cfg.env_id,
        "frames": cfg.frames,
        "seeds": cfg.seeds,
        "heuristic": heuristic,
        "success_level": success_level(cfg.env_id),
        **measured,
        "curves": {"frames": points, **measured["curves"]},
        "wall_seconds": wall,
        "train_seconds": {a: [r.get("train_seconds", 0.0) for r in rs] for a, rs in runs.items()},
    }
    report(summary, run.dir)
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
