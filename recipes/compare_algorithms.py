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

import matplotlib.pyplot as plt
import numpy as np
import torch

from pipeline.algos import a2c, reinforce
from pipeline.algos.protocol import EVAL_SEED, TEST_SEED, success_level
from pipeline.analysis import aggregate
from pipeline.analysis.evaluation import evaluate
from pipeline.envs import time_limit
from pipeline.modules.policies import heuristic_policy
from pipeline.modules.policy_set import bases_for
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.parallel import StudyConfig, recipe_job_of, resumed, run_jobs, validate_study
from pipeline.run.rundir import save_figure, write_json

ALGORITHMS = ("a2c", "reinforce", "reinforce_baseline", "heuristic")
ENVS = ("CartPole-v1", "CartPole-v0", "Acrobot-v1")


@dataclass(frozen=True)
class Config(RunConfig, StudyConfig):
    """A2C, REINFORCE (with and without a baseline) and the best heuristic across seeds."""

    env_id: str = "CartPole-v1"
    """CartPole-v1, CartPole-v0 or Acrobot-v1 (the envs with heuristics)."""
    algorithms: tuple[str, ...] = ALGORITHMS
    """Which of a2c, reinforce, reinforce_baseline, heuristic to compare."""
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
    baseline = algorithm.endswith("baseline")
    rcfg = reinforce.Config(**common, seeds=1, baseline="with" if baseline else "without", out=out, overwrite=True)
    return recipe_job_of(key, "reinforce_linear", rcfg, summary=f"{reinforce.run_name(baseline, seed)}/summary.json")


def run_of(s: dict) -> dict:
    """What the comparison keeps of a run's summary: its evaluations and its test."""
    return {
        "evaluations": s["evaluations"],
        "test": s["test"]["mean"],
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
    }


def best_heuristic(cfg: Config) -> tuple[str, dict]:
    """The heuristic with the highest mean on the evaluation seeds (first on ties), and its test."""
    names = bases_for(cfg.env_id)[0]
    scores = {
        n: evaluate(cfg.env_id, heuristic_policy(cfg.env_id, n), 100, EVAL_SEED)["returns"].mean().item() for n in names
    }
    name = max(names, key=lambda n: scores[n])
    policy = heuristic_policy(cfg.env_id, name)
    evals = evaluate(cfg.env_id, policy, cfg.eval_episodes, EVAL_SEED)["returns"].mean().item()
    test = evaluate(cfg.env_id, policy, cfg.test_episodes, TEST_SEED)["returns"].mean().item()
    return name, {"evaluations": None, "eval_mean": evals, "test": test}


def curve_of(run: dict, points: list[int]) -> list[float]:
    """A run's evaluation at each point: the first evaluation at or past it (both learners evaluate at the
    first update past every multiple of --eval-every: A2C within one 160-frame batch, REINFORCE within one batch
    of 16 episodes, up to 8,000 frames on CartPole-v1, so its curve is drawn slightly early)."""
    if run["evaluations"] is None:  # the heuristic does not learn: its one evaluation at every point
        return [run["eval_mean"]] * len(points)
    return [next(e["mean"] for e in run["evaluations"] if e["frames"] >= p) for p in points]


def main(cfg: Config) -> dict:
    cfg = resumed(cfg)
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
        heuristic, h = best_heuristic(cfg)
        runs["heuristic"] = [h] * cfg.seeds
    runs = {a: runs[a] for a in cfg.algorithms}  # in the order asked for

    # Aggregate across seeds: curves, final IQM, pairs, profiles
    scores = {a: [r["test"] for r in rs] for a, rs in runs.items()}
    curves = {a: aggregate.curve_intervals([curve_of(r, points) for r in rs], seed=cfg.seed) for a, rs in runs.items()}
    final = {a: aggregate.iqm_interval(s, seed=cfg.seed) for a, s in scores.items()}
    # tests between learners only: the heuristic has one measurement, not K runs (its K copies are not samples)
    pairs = aggregate.pairwise({a: s for a, s in scores.items() if a != "heuristic"}, seed=cfg.seed)
    versus = (
        {
            a: aggregate.probability_of_improvement(s, scores["heuristic"], seed=cfg.seed)
            for a, s in scores.items()
            if a != "heuristic"
        }
        if "heuristic" in scores
        else {}
    )
    everything = np.concatenate([np.asarray(s) for s in scores.values()])
    taus = np.linspace(
        min(everything.min(), 0.0) if cfg.env_id.startswith("CartPole") else everything.min(),
        time_limit(cfg.env_id) if cfg.env_id.startswith("CartPole") else everything.max(),
        51,
    )
    profiles = {a: aggregate.performance_profile(s, taus, seed=cfg.seed) for a, s in scores.items()}
    wall = time.perf_counter() - t0

    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    for a in cfg.algorithms:
        for p, y in zip(points, curves[a]["estimate"], strict=False):
            logger.log_scalar(f"eval/{a}/iqm_return", y, step=p)
        logger.log_scalar(f"test/{a}/iqm_return", final[a]["iqm"], step=cfg.frames)
    logger.experiment.close()
    plot(cfg, points, curves, final, profiles, run.dir)
    summary = {
        "env_id": cfg.env_id,
        "frames": cfg.frames,
        "seeds": cfg.seeds,
        "heuristic": heuristic,
        "success_level": success_level(cfg.env_id),
        "scores": scores,
        "final": final,
        "pairs": pairs,
        "versus_heuristic": versus,
        "curves": {"frames": points, **curves},
        "profiles": profiles,
        "wall_seconds": wall,
        "train_seconds": {a: [r.get("train_seconds", 0.0) for r in rs] for a, rs in runs.items()},
    }
    write_json(run.dir / "summary.json", summary)
    print(report(summary, cfg))
    print(f"wall time {wall:.0f} s; run directory: {run.dir}")
    return summary


def print_done(job, summary: dict) -> None:
    print(f"{job.key}: test {summary['test']['mean']:.1f}, {summary['train_seconds']:.1f} s of training", flush=True)


def report(s: dict, cfg: Config) -> str:
    lines = [
        f"{s['env_id']}, {s['seeds']} seeds x {s['frames']:,} frames; score = 100-play test mean of the last model"
        + (f"; heuristic: {s['heuristic']}" if s["heuristic"] else ""),
        f"{'algorithm':<20} {'IQM':>7} {'95% CI':>18} {'mean':>7} {'min':>7} {'max':>7}",
    ]
    for a, f in s["final"].items():
        x = np.asarray(s["scores"][a])
        lines.append(
            f"{a:<20} {f['iqm']:>7.1f} [{f['ci_low']:>7.1f}, {f['ci_high']:>7.1f}] {x.mean():>7.1f} "
            f"{x.min():>7.1f} {x.max():>7.1f}"
        )
    lines.append(f"\n{'pair (a vs b)':<42} {'P(a > b) [95% CI]':<20} {'mean diff':>10} {'Welch p':>9} {'Holm p':>9}")
    for p in s["pairs"]:
        pi = p["prob_improvement"]
        cell = f"{pi['estimate']:.2f} [{pi['ci_low']:.2f}, {pi['ci_high']:.2f}]"
        lines.append(
            f"{p['a'] + ' vs ' + p['b']:<42} {cell:<20} {p['mean_difference']:>+10.1f} {p['welch_p']:>9.2g} "
            f"{p['p_holm']:>9.2g}"
        )
    for a, pi in s["versus_heuristic"].items():
        lines.append(
            f"{a + ' vs the heuristic':<42} {pi['estimate']:.2f} [{pi['ci_low']:.2f}, {pi['ci_high']:.2f}]"
            f"   (no test: the heuristic has one measurement, not {s['seeds']} runs)"
        )
    return "\n".join(lines)


def plot(cfg: Config, points, curves, final, profiles, run_dir) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, c in curves.items():
        ax.plot(points, c["estimate"], label=a)
        ax.fill_between(points, c["ci_low"], c["ci_high"], alpha=0.2)
    ax.set(
        xlabel="frames",
        ylabel="greedy evaluation return (IQM over seeds)",
        title=f"Sample efficiency on {cfg.env_id}: IQM with 95% bootstrap bands",
    )
    ax.legend()
    save_figure(fig, run_dir / "sample_efficiency.png")
    fig, ax = plt.subplots(figsize=(6, 0.6 * len(final) + 1.5))
    names = list(final)
    for i, a in enumerate(names):
        f = final[a]
        ax.errorbar(f["iqm"], i, xerr=[[f["iqm"] - f["ci_low"]], [f["ci_high"] - f["iqm"]]], fmt="o", capsize=4)
    ax.set_yticks(range(len(names)), names)
    ax.set(
        xlabel="final test return: IQM over seeds, 95% bootstrap CI", title=f"{cfg.seeds} seeds, {cfg.frames:,} frames"
    )
    save_figure(fig, run_dir / "final_iqm.png")
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, p in profiles.items():
        ax.step(p["tau"], p["fraction"], where="post", label=a)
        ax.fill_between(p["tau"], p["ci_low"], p["ci_high"], step="post", alpha=0.2)
    ax.set(xlabel="test return tau", ylabel="fraction of runs with score >= tau", title="Performance profiles")
    ax.legend()
    save_figure(fig, run_dir / "performance_profiles.png")


if __name__ == "__main__":
    run_cli(Config, main)
