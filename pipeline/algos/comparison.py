"""What the comparison of learners across training seeds measures and reports (``recipes/compare_algorithms.py``
trains them): each run's score and curve, the best heuristic's, the aggregates across seeds, the printed tables
and the figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from pipeline.algos.protocol import EVAL_SEED, TEST_SEED
from pipeline.analysis import aggregate
from pipeline.analysis.evaluation import evaluate
from pipeline.envs import time_limit
from pipeline.modules.policies import heuristic_policy
from pipeline.modules.policy_set import bases_for
from pipeline.run.rundir import save_figure, write_json


def run_of(s: dict) -> dict:
    """What the comparison keeps of a run's summary: its evaluations and its test."""
    return {
        "evaluations": s["evaluations"],
        "test": s["test"]["mean"],
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
    }


def print_done(job, summary: dict) -> None:
    print(f"{job.key}: test {summary['test']['mean']:.1f}, {summary['train_seconds']:.1f} s of training", flush=True)


def best_heuristic(env_id: str, eval_episodes: int, test_episodes: int) -> tuple[str, dict]:
    """The heuristic with the highest mean on the evaluation seeds (first on ties), and its test."""
    names = bases_for(env_id)[0]
    scores = {n: evaluate(env_id, heuristic_policy(env_id, n), 100, EVAL_SEED)["returns"].mean().item() for n in names}
    name = max(names, key=lambda n: scores[n])
    policy = heuristic_policy(env_id, name)
    evals = evaluate(env_id, policy, eval_episodes, EVAL_SEED)["returns"].mean().item()
    test = evaluate(env_id, policy, test_episodes, TEST_SEED)["returns"].mean().item()
    return name, {"evaluations": None, "eval_mean": evals, "test": test}


def curve_of(run: dict, points: list[int]) -> list[float]:
    """A run's evaluation at each point: the first evaluation at or past it (both learners evaluate at the
    first update past every multiple of --eval-every: A2C within one 160-frame batch, REINFORCE within one batch
    of 16 episodes, up to 8,000 frames on CartPole-v1, so its curve is drawn slightly early)."""
    if run["evaluations"] is None:  # the heuristic does not learn: its one evaluation at every point
        return [run["eval_mean"]] * len(points)
    return [next(e["mean"] for e in run["evaluations"] if e["frames"] >= p) for p in points]


def across_seeds(runs: dict[str, list[dict]], points: list[int], env_id: str, seed: int) -> dict:
    """The runs of each algorithm aggregated across seeds: scores, curves, final IQM, pairs, profiles."""
    scores = {a: [r["test"] for r in rs] for a, rs in runs.items()}
    curves = {a: aggregate.curve_intervals([curve_of(r, points) for r in rs], seed=seed) for a, rs in runs.items()}
    final = {a: aggregate.iqm_interval(s, seed=seed) for a, s in scores.items()}
    # tests between learners only: the heuristic has one measurement, not K runs (its K copies are not samples)
    pairs = aggregate.pairwise({a: s for a, s in scores.items() if a != "heuristic"}, seed=seed)
    versus = (
        {
            a: aggregate.probability_of_improvement(s, scores["heuristic"], seed=seed)
            for a, s in scores.items()
            if a != "heuristic"
        }
        if "heuristic" in scores
        else {}
    )
    everything = np.concatenate([np.asarray(s) for s in scores.values()])
    taus = np.linspace(
        min(everything.min(), 0.0) if env_id.startswith("CartPole") else everything.min(),
        time_limit(env_id) if env_id.startswith("CartPole") else everything.max(),
        51,
    )
    profiles = {a: aggregate.performance_profile(s, taus, seed=seed) for a, s in scores.items()}
    return {
        "scores": scores,
        "final": final,
        "pairs": pairs,
        "versus_heuristic": versus,
        "curves": curves,
        "profiles": profiles,
    }


def report(s: dict, run_dir: Path) -> None:
    """Draw the figures, write ``summary.json`` (``s``) and print the tables and the wall time."""
    plot(s, run_dir)
    write_json(run_dir / "summary.json", s)
    print(table_text(s))
    print(f"wall time {s['wall_seconds']:.0f} s; run directory: {run_dir}")


def table_text(s: dict) -> str:
    """The final IQM of each algorithm with its interval, and each pair's probability of improvement and tests."""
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


def plot(s: dict, run_dir: Path) -> None:
    """The sample-efficiency curves, the final IQMs with their intervals and the performance profiles."""
    points = s["curves"]["frames"]
    curves = {a: c for a, c in s["curves"].items() if a != "frames"}
    final, profiles = s["final"], s["profiles"]
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, c in curves.items():
        ax.plot(points, c["estimate"], label=a)
        ax.fill_between(points, c["ci_low"], c["ci_high"], alpha=0.2)
    ax.set(
        xlabel="frames",
        ylabel="greedy evaluation return (IQM over seeds)",
        title=f"Sample efficiency on {s['env_id']}: IQM with 95% bootstrap bands",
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
        xlabel="final test return: IQM over seeds, 95% bootstrap CI",
        title=f"{s['seeds']} seeds, {s['frames']:,} frames",
    )
    save_figure(fig, run_dir / "final_iqm.png")
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, p in profiles.items():
        ax.step(p["tau"], p["fraction"], where="post", label=a)
        ax.fill_between(p["tau"], p["ci_low"], p["ci_high"], step="post", alpha=0.2)
    ax.set(xlabel="test return tau", ylabel="fraction of runs with score >= tau", title="Performance profiles")
    ax.legend()
    save_figure(fig, run_dir / "performance_profiles.png")
