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

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import torch
from torchrl.collectors import bootstrap_estimate

from pipeline.algos import a2c
from pipeline.algos.protocol import TEST_SEED
from pipeline.analysis.evaluation import evaluate
from pipeline.analysis.stats import adjust, compare
from pipeline.envs import time_limit
from pipeline.reproduction.coursework import fig9_table
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.parallel import StudyConfig, recipe_job_of, resumed, run_jobs, validate_study
from pipeline.run.rundir import save_figure, write_json

ENVS = ("CartPole-v0", "CartPole-v1")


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


def sweep_models(sweep: Path, rule: str, env_id: str) -> list[Path]:
    """The run directories of a finished sweep's selected configuration (one per seed), by ``rule``."""
    path = Path(sweep) / "summary.json"
    try:
        summary = json.loads(path.read_text())
        chosen = summary["best_by_report_rule" if rule == "report" else "best"]
        dirs = [Path(d) for d in chosen["trial_dirs"]]
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"{str(sweep)!r} is not a finished a2c_sweep directory (no readable summary.json with "
            "a selected configuration)"
        ) from None
    if summary.get("env_id", "CartPole-v1") != env_id:
        raise ConfigError(f"{str(sweep)!r} is a sweep on {summary.get('env_id')}, not {env_id}")
    for d in dirs:
        if not (d / "last_model.pt").exists():
            raise ConfigError(f"{str(sweep)!r}: its selected trial {str(d)!r} has no last_model.pt")
    return dirs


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
    cfg = resumed(cfg)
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

    matrix = []
    for (trained_on, tested_on), r in returns.items():
        means = r.mean(1)
        ci = bootstrap_estimate(means, statistic="mean", generator=torch.Generator().manual_seed(cfg.seed))
        matrix.append(
            {
                "trained_on": trained_on,
                "tested_on": tested_on,
                "min": r.min().item(),
                "max": r.max().item(),
                "std": r.std().item(),
                "var": r.var().item(),
                "mean": r.mean().item(),
                "ci_low": ci["ci_low"].item(),
                "ci_high": ci["ci_high"].item(),
                "seeds": means.tolist(),
                "per_seed": [
                    {"min": x.min().item(), "max": x.max().item(), "std": x.std().item(), "mean": x.mean().item()}
                    for x in r
                ],
            }
        )
    comparisons = []
    for tested_on in ENVS:
        a, b = returns[("CartPole-v0", tested_on)], returns[("CartPole-v1", tested_on)]
        comparisons.append(
            {
                "tested_on": tested_on,
                "a": "trained on CartPole-v0",
                "b": "trained on CartPole-v1",
                **compare(a.flatten(), b.flatten(), seed=cfg.seed),
            }
        )
    for c, p in zip(comparisons, adjust([c["welch_p"] for c in comparisons], "holm"), strict=False):
        c["p_holm"] = p
    verdict, per_seed = judge(returns, runs, converged)
    wall = time.perf_counter() - t0

    logger = open_logger(run.dir)
    log_metadata(logger, run.record)
    for m in matrix:
        logger.log_scalar(f"test/{m['trained_on']}_on_{m['tested_on']}/mean_return", m["mean"], step=0)
    logger.experiment.close()
    plot(returns, run.dir / "test_rewards.png")
    summary = {
        "matrix": matrix,
        "comparisons": comparisons,
        "verdict": verdict,
        "per_seed": per_seed,
        "wall_seconds": wall,
        "runs": {k: [str(p) for p in v] for k, v in runs.items()},
    }
    write_json(run.dir / "summary.json", summary)

    print(fig9_table(matrix))
    for c in comparisons:
        print(
            f"on {c['tested_on']}: v0-trained minus v1-trained {c['paired_difference']:+.1f} "
            f"[{c['paired_ci_low']:+.1f}, {c['paired_ci_high']:+.1f}], P(v0 better) {c['prob_improvement']:.2f}, "
            f"Holm p {c['p_holm']:.2g}"
        )
    print(verdict)
    print(f"wall time {wall:.0f} s; run directory: {run.dir}")
    return summary


def judge(returns, runs, converged) -> tuple[str, list]:
    """One sentence on the coursework's surprise (a v0-trained model beats the v1-trained one on v1)."""
    v0, v1 = returns[("CartPole-v0", "CartPole-v1")].mean(1), returns[("CartPole-v1", "CartPole-v1")].mean(1)
    per_seed = []
    for k, (a, b) in enumerate(zip(v0.tolist(), v1.tolist(), strict=False)):
        s1 = converged[("CartPole-v1", str(runs["CartPole-v1"][k]))]
        per_seed.append(
            {
                "seed_index": k,
                "v0_model_on_v1": a,
                "v1_model_on_v1": b,
                "v0_wins": a > b,
                "v1_model_solved_its_env": s1.get("frames_to_solve") is not None and b >= 475,
            }
        )
    wins = [p for p in per_seed if p["v0_wins"]]
    if not wins:
        return (
            f"The surprise does not hold: on CartPole-v1 no v0-trained model beat the v1-trained model of the same "
            f"seed (v0-trained {v0.mean():.1f} against v1-trained {v1.mean():.1f} on average)."
        ), per_seed
    why = [
        ("the v1 model had not converged" if not p["v1_model_solved_its_env"] else "both had converged") for p in wins
    ]
    seeds = ", ".join(f"{p['seed_index']} ({w})" for p, w in zip(wins, why, strict=False))
    return (
        f"The surprise holds for {len(wins)} of {len(per_seed)} training seeds (seed index {seeds}); "
        f"on average v0-trained {v0.mean():.1f} against v1-trained {v1.mean():.1f} on CartPole-v1."
    ), per_seed


def plot(returns: dict, path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey=True)
    for ax, ((trained_on, tested_on), r) in zip(axes.flatten(), returns.items(), strict=False):
        for k, row in enumerate(r):
            ax.plot(row.numpy(), lw=0.8, label=f"seed {k}")
        ax.set_title(f"trained on {trained_on}, tested on {tested_on}")
        ax.set_xlabel("play")
        ax.axhline(time_limit(tested_on), color="gray", ls=":")
    axes[0, 0].set_ylabel("reward"), axes[1, 0].set_ylabel("reward")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path)


if __name__ == "__main__":
    run_cli(Config, main)
