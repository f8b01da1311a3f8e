"""Where each tabular learner stands on the QMaze: sizes x learners x seeds, judged exactly.

For every (size, learner, seed) one run of the fused engine (B = 100 agents, gamma 0.99, alpha 0.1,
epsilon 1.0 x 0.999 per episode, move_prob 0.6, cap 10 * size**2) on the layout ``prim_maze(size, seed)``;
its greedy policy is scored exactly at every rung of an episode ladder (learning goes on from rung to
rung), and the first rung that meets both aims is reported: success within the cap >= 99% and expected
episode length <= 1.1x the fewest possible. A run stops at the first rung meeting them, at the last
rung, or once its training time passes ``--max-seconds``. Prints a markdown table per run and a
summary per (size, learner); writes ``study_tabular_learners.png`` (seconds to the aims).

    python benchmarks/study_tabular_learners.py [--sizes 15 40 60 100] [--seeds 100 101 102 103 104]
"""

from __future__ import annotations

import argparse
import statistics
import time

import matplotlib.pyplot as plt
import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import score_policy, solve_optimum

LEARNERS = {  # name: (initial value: "max" = the largest reward, bonus, planning)
    "Q-learning": (0.0, 0.0, 0),
    "Q + optimistic init": ("max", 0.0, 0),
    "Q + count bonus 5": (0.0, 5.0, 0),
    "Dyna-Q n=8": (0.0, 0.0, 8),
    "Dyna-Q n=8 + optimistic init (default)": ("max", 0.0, 8),
}
LADDER = (50, 100, 200, 500, 1000, 2000)


def ladder(engine, mdp, opt, gamma: float, rungs, max_seconds: float):
    """Train ``engine`` rung by rung (episodes), yielding ``(training seconds, frames, exact scores)`` of the
    greedy policy at each rung reached; stops at the last rung or once training passes ``max_seconds``."""
    train, frames = 0.0, 0
    for rung in rungs:
        t = time.perf_counter()
        while engine.finished < rung and train + time.perf_counter() - t < max_seconds:
            frames += int(engine.run_call(rung)["frames"])
        train += time.perf_counter() - t
        yield train, frames, score_policy(mdp, opt, engine.table.argmax(-1), gamma)
        if train >= max_seconds:
            return


def run(size: int, learner: str, seed: int, max_seconds: float) -> dict:
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(size, seed=seed)), 0.6, 10 * size * size)
    opt = solve_optimum(mdp, 0.99)
    init, bonus, planning = LEARNERS[learner]
    init = float(mdp.reward.max()) if init == "max" else init
    table = torch.full((mdp.num_states, 4), init)
    engine = TabularEngine(
        mdp, table, num_envs=100, alpha=0.1, gamma=0.99, bonus=bonus, planning=planning, seed=seed, steps_per_call=256
    )
    compile_s = engine.compile_now()
    row: dict = {}
    for train, frames, s in ladder(engine, mdp, opt, 0.99, LADDER, max_seconds):
        row = {
            "size": size,
            "learner": learner,
            "seed": seed,
            "episodes": engine.finished,
            "seconds": train,
            "frames": frames,
            "success": s["greedy_success_rate"],
            "gap": s["normalised_gap"],
            "steps": s["greedy_expected_steps"],
            "fewest": opt.optimal_expected_steps,
            "compile": compile_s,
        }
        row["met"] = row["success"] >= 0.99 and row["steps"] <= 1.1 * row["fewest"]
        if row["met"]:
            break
    return row


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[15, 40, 60, 100])
    parser.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102, 103, 104])
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS))
    parser.add_argument("--max-seconds", type=float, default=60.0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch._dynamo.config.cache_size_limit = 10_000  # one compiled engine per run; never fall back to eager
    rows = []
    print("| size | learner | seed | met | episodes | train s | success | gap | E[steps] / fewest |")
    print("|---|---|---|---|---|---|---|---|---|", flush=True)
    for size in args.sizes:
        for learner in args.learners:
            for seed in args.seeds:
                r = run(size, learner, seed, args.max_seconds)
                rows.append(r)
                print(
                    f"| {size} | {learner} | {seed} | {'yes' if r['met'] else 'no'} | {r['episodes']:,} | "
                    f"{r['seconds']:.1f} | {r['success']:.1%} | {r['gap']:.3f} | "
                    f"{r['steps']:,.1f} / {r['fewest']:.1f} |",
                    flush=True,
                )
    print(
        "\n| size | learner | seeds meeting both aims | median episodes there | median train s there | "
        "worst E[steps] / fewest |"
    )
    print("|---|---|---|---|---|---|")
    for size in args.sizes:
        for learner in args.learners:
            rs = [r for r in rows if r["size"] == size and r["learner"] == learner]
            met = [r for r in rs if r["met"]]
            med = lambda k, met=met: f"{statistics.median(r[k] for r in met):,.1f}" if met else "-"  # noqa: E731
            worst = max(r["steps"] / r["fewest"] for r in rs)
            print(f"| {size} | {learner} | {len(met)}/{len(rs)} | {med('episodes')} | {med('seconds')} | {worst:.2f} |")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for learner in args.learners:
        xs = [r["size"] for r in rows if r["learner"] == learner]
        ys = [r["seconds"] if r["met"] else float("nan") for r in rows if r["learner"] == learner]
        ax.plot(xs, ys, "o", alpha=0.7, label=learner)
    ax.set(
        xlabel="maze size",
        ylabel="training seconds to both aims (missing: not met)",
        yscale="log",
        title="QMaze: time to a near-shortest policy, per learner and seed",
    )
    ax.legend(fontsize=7)
    fig.savefig("study_tabular_learners.png", dpi=120, bbox_inches="tight")


if __name__ == "__main__":
    main()
