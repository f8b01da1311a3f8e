"""Task 4: A2C trained on CartPole-v0 and on CartPole-v1, each tested on both envs.

Trains (or loads) one model per env and training seed with the same configuration, tests every
model with 100 plays on both envs (the same test seeds for every model), prints the coursework report's
figure-9 table with 95% intervals over training seeds, the paired comparison of v0- against
v1-trained models on each env, and says whether the coursework's surprise holds.

    python recipes/cross_eval.py --seeds 5                  # the 10 trainings side by side on every core (Ray)
    python recipes/cross_eval.py --resume runs/cross_eval/<stamp>   # finish a killed run: finished models kept
    python recipes/cross_eval.py --v0-runs runs/a2c_cartpole/A runs/a2c_cartpole/B --v1-runs ...
    python recipes/cross_eval.py --v0-sweep runs/a2c_sweep/V0 --v1-sweep runs/a2c_sweep/V1   # Task 4 from the sweeps
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import matplotlib

matplotlib.use("Agg")
import torch

from pipeline.algos import a2c
from pipeline.algos.a2c.cross_eval import ENVS, comparisons_of, judge, matrix_of, report, sweep_models
from pipeline.algos.protocol import TEST_SEED
from pipeline.analysis.evaluation import evaluate
from pipeline.reproduction.coursework import fig9_table
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.parallel import StudyConfig, recipe_job_of, resumed, run_jobs, validate_study


@dataclass(frozen=True)
class Config(RunConfig, StudyConfig):
    """Cross-test of A2C models trained on CartPole-v0 and CartPole-v1."""

    seeds: int = 5
    """Training seeds per env (seed, seed + 1, ...)."""
    plays: int = 100
    """Test plays per model and env."""
    frames: int = 500_000
    """Training budget per model (the A2C recipe's --frames; early stopping applies)."""
    early_stop: int = 3
    """The A2C recipe's --early-stop."""
    v0_runs: tuple[Path, ...] = ()
    """Finished a2c_cartpole run directories of CartPole-v0 models (instead of training)."""
    v1_runs: tuple[Path, ...] = ()
    """Finished a2c_cartpole run directories of CartPole-v1 models."""
    v0_sweep: Path | None = None
    """A finished a2c_sweep on CartPole-v0 (--env-id CartPole-v0): its selected configuration's models (every seed)."""
    v1_sweep: Path | None = None
    """A finished a2c_sweep on CartPole-v1, selected by the same rule."""
    rule: Literal["report", "iqm"] = "report"
    """How a sweep's model is selected: report (the coursework report's Fig 5 sort, as its Task 4 did) or iqm (the
    project's rule: the test-return IQM over seeds)."""


def validate(cfg: Config) -> None:
    validate_study(cfg)
    if cfg.seeds < 1 or cfg.plays < 2 or cfg.frames < 1 or cfg.early_stop < 0:
        raise ConfigError(
            f"--seeds and --frames must be >= 1, --plays >= 2 and --early-stop >= 0, got {cfg.seeds}, "
            f"{cfg.frames}, {cfg.plays}, {cfg.early_stop}"
        )
    if bool(cfg.v0_runs) != bool(cfg.v1_runs) or len(cfg.v0_runs) != len(cfg.v1_runs):
        raise ConfigError("give --v0-runs and --v1-runs together, the same number of each")
    if (cfg.v0_sweep is None) != (cfg.v1_sweep is None) or (cfg.v0_sweep is not None and cfg.v0_runs):
        raise ConfigError("give --v0-sweep and --v1-sweep together, and not with --v0-runs / --v1-runs")
    if cfg.v0_sweep is not None:
        for env_id, sweep in zip(ENVS, (cfg.v0_sweep, cfg.v1_sweep), strict=False):
            sweep_models(sweep, cfg.rule, env_id)  # refused now, before any directory is made
    for path in (*cfg.v0_runs, *cfg.v1_runs):
        if not (Path(path) / "last_model.pt").exists():
            raise ConfigError(f"{str(path)!r} is not a finished a2c_cartpole run (no last_model.pt)")


def train_models(cfg: Config, run_dir: Path) -> dict[str, list[Path]]:
    runs = {env: [] for env in ENVS}
    if cfg.v0_sweep is not None:
        return {
            env_id: sweep_models(sweep, cfg.rule, env_id)
            for env_id, sweep in zip(ENVS, (cfg.v0_sweep, cfg.v1_sweep), strict=True)
        }
    if cfg.v0_runs:
        return {"CartPole-v0": list(cfg.v0_runs), "CartPole-v1": list(cfg.v1_runs)}
    # the trainings are independent: side by side on Ray (pipeline.run.parallel), each stored as it finishes
    jobs = []
    for env_id in ENVS:
        for k in range(cfg.seeds):
            out = run_dir.resolve() / "models" / f"{env_id}_seed{cfg.seed + k}"
            model = a2c.Config(
                env_id=env_id,
                seed=cfg.seed + k,
                frames=cfg.frames,
                early_stop=cfg.early_stop,
                out=out,
                overwrite=True,
                progress=False,
                device=cfg.device,
            )
            jobs.append(recipe_job_of(f"{env_id}_seed{cfg.seed + k}", "a2c_cartpole", model))
            runs[env_id].append(out)
    run_jobs(jobs, run_dir / "results", cpus=cfg.cpus, address=cfg.address)
    return runs


def main(cfg: Config) -> dict:
    cfg = resumed(cfg, "cross_eval")
    validate(cfg)
    run = start_run(cfg, "cross_eval")
    t0 = time.perf_counter()
    runs = train_models(cfg, run.dir)

    # Test every model on both envs, same test seeds for all
    returns = {}  # (trained_on, tested_on) -> [seeds, plays]
    converged = {}
    for trained_on, dirs in runs.items():
        for d in dirs:
            converged[(trained_on, str(d))] = a2c.read_summary(d)
        for tested_on in ENVS:
            per_model = []
            for d in dirs:
                actor, _ = a2c.load_actor(d, "last", tested_on)
                per_model.append(evaluate(tested_on, actor, cfg.plays, TEST_SEED, deterministic=True)["returns"])
            returns[(trained_on, tested_on)] = torch.stack(per_model)

    matrix = matrix_of(returns, cfg.seed)
    comparisons = comparisons_of(returns, cfg.seed)
    verdict, per_seed = judge(returns, runs, converged)
    wall = time.perf_counter() - t0

    logger = open_logger(run.dir)
    log_metadata(logger, run.record)
    for m in matrix:
        logger.log_scalar(f"test/{m['trained_on']}_on_{m['tested_on']}/mean_return", m["mean"], step=0)
    logger.experiment.close()
    summary = {
        "matrix": matrix,
        "comparisons": comparisons,
        "verdict": verdict,
        "per_seed": per_seed,
        "wall_seconds": wall,
        "runs": {k: [str(p) for p in v] for k, v in runs.items()},
    }
    report(summary, returns, run.dir, fig9_table(matrix))
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
