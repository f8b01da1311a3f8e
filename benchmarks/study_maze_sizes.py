"""The solve preset's learner x maze size, on layouts no test uses, judged exactly at the objective's gamma.

For every (size, learner, layout) one run of the fused engine (B = 100 agents, alpha 0.1, epsilon the learner's x
0.999 per episode, move_prob 0.6, cap 10 * size**2) on ``prim_maze(size, layout)``; its greedy policy is scored
exactly (``pipeline.tabular.scoring``) at every rung of an episode ladder (learning goes on from rung to rung), and
the first rung that meets both aims is reported: success within the cap >= 99% and expected steps <= 1.05x the
fewest possible. A run stops at the first rung meeting them, at the last rung, or once its training time passes
``--max-seconds``. Appends one JSON line per run to ``--out`` (so a long study can be run size by size), prints a
markdown table, and ``--plot`` draws the JSON lines as a PNG (steps ratio and training seconds against size).

    flock /tmp/pipeline_cpu.lock python benchmarks/study_maze_sizes.py --sizes 40 100 --out docs/study_maze_sizes.jsonl
    python benchmarks/study_maze_sizes.py --plot docs/study_maze_sizes.jsonl
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import torch
from study_tabular_learners import ladder  # this folder's sibling script (on sys.path when run)

from pipeline.algos.tabular_td.presets import PRESETS
from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import solve_optimum

SOLVE = PRESETS["solve"]
LEARNERS = {  # name: (gamma, initial value: "max" = the largest reward, planning, initial epsilon, sweeps)
    "Dyna-Q n=8, optimistic, gamma 1 (solve preset)": (1.0, "max", SOLVE["planning"], SOLVE["eps_init"], 0),
    "Dyna-Q n=8, optimistic, gamma 1, epsilon 1.0 (solve preset before)": (1.0, "max", 8, 1.0, 0),
    "Dyna-Q n=8, optimistic, gamma 0.99 (the old preset)": (0.99, "max", 8, 1.0, 0),
    "Dyna sweeps m=32, optimistic, gamma 1": (1.0, "max", 0, SOLVE["eps_init"], 32),
    "Dyna sweeps m=8, optimistic, gamma 1": (1.0, "max", 0, SOLVE["eps_init"], 8),
    "Dyna-Q n=2, optimistic, gamma 1": (1.0, "max", 2, SOLVE["eps_init"], 0),
    "Dyna-Q n=4, optimistic, gamma 1": (1.0, "max", 4, SOLVE["eps_init"], 0),
}
LAYOUTS = (1000, 1001, 1002, 1003, 1004)  # no test, doc or study uses these seeds
LADDER = (50, 100, 200, 300, 500, 700, 1000, 1500, 2000, 3000, 4000, 6000, 8000, 10000, 15000, 20000)
AIMS = (0.99, 1.05)  # success within the cap, expected steps over the fewest


def run(size: int, learner: str, layout: int, max_seconds: float, first_rung: int = 0) -> dict:
    t = time.perf_counter()
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(size, seed=layout)), 0.6, 10 * size * size)
    gamma, init, planning, eps_init, sweeps = LEARNERS[learner]
    opt = solve_optimum(mdp, gamma)
    solve_s = time.perf_counter() - t
    init = float(mdp.reward.max()) if init == "max" else init
    table = torch.full((mdp.num_states, 4), init)
    engine = TabularEngine(
        mdp,
        table,
        num_envs=100,
        alpha=0.1,
        gamma=gamma,
        planning=planning,
        sweeps=sweeps,
        eps_init=eps_init,
        seed=layout,
        steps_per_call=256,
    )
    compile_s = engine.compile_now()
    row: dict = {}
    for train, frames, s in ladder(engine, mdp, opt, gamma, [r for r in LADDER if r >= first_rung], max_seconds):
        row = {
            "size": size,
            "learner": learner,
            "layout": layout,
            "episodes": engine.finished,
            "train_seconds": train,
            "frames": frames,
            "success": s["greedy_success_rate"],
            "steps_ratio": s["steps_ratio"],
            "expected_steps": s["greedy_expected_steps"],
            "fewest": opt.optimal_expected_steps,
            "vstar_greedy_steps": opt.vstar_greedy_expected_steps,
            "compile_seconds": compile_s,
            "solver_seconds": solve_s,
            # the process's peak so far: run one size per invocation for a size's own peak
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        }
        row["met"] = bool(row["success"] >= AIMS[0] and row["steps_ratio"] <= AIMS[1])
        if row["met"]:
            break
    return row


def table(rows: list[dict]) -> str:
    lines = [
        "| size | learner | layouts meeting both aims | worst success | worst steps ratio | median train s | "
        "max train s | episodes (max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for size in sorted({r["size"] for r in rows}):
        for learner in LEARNERS:
            rs = [r for r in rows if r["size"] == size and r["learner"] == learner]
            if not rs:
                continue
            secs = sorted(r["train_seconds"] for r in rs)
            lines.append(
                f"| {size} | {learner} | {sum(r['met'] for r in rs)}/{len(rs)} | "
                f"{min(r['success'] for r in rs):.1%} | {max(r['steps_ratio'] for r in rs):.3f} | "
                f"{secs[len(secs) // 2]:.1f} | {secs[-1]:.1f} | {max(r['episodes'] for r in rs):,} |"
            )
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, learner in enumerate(x for x in LEARNERS if any(r["learner"] == x for r in rows)):
        rs = [r for r in rows if r["learner"] == learner]
        xs = [r["size"] * (1 + 0.03 * (i - 0.5)) for r in rs]
        a.plot(xs, [r["steps_ratio"] for r in rs], "o", alpha=0.7, label=learner)
        b.plot(xs, [r["train_seconds"] for r in rs], "o", alpha=0.7, label=learner)
    a.axhline(AIMS[1], color="k", lw=0.8, ls="--")
    a.set(xscale="log", xlabel="maze size", ylabel="expected steps / fewest (greedy, exact)", ylim=(0.95, 1.2))
    a.set_title("steps against the fewest (aim: <= 1.05, dashed)", fontsize=9)
    b.set(xscale="log", yscale="log", xlabel="maze size", ylabel="training seconds")
    b.set_title("training time to the aims (or the budget)", fontsize=9)
    a.legend(fontsize=7)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 100, 200])
    parser.add_argument("--layouts", type=int, nargs="+", default=list(LAYOUTS))
    parser.add_argument("--learners", nargs="+", default=list(LEARNERS)[:1], help=f"of {list(LEARNERS)}")
    parser.add_argument("--max-seconds", type=float, default=300.0)
    parser.add_argument("--out", type=Path, default=Path("study_maze_sizes.jsonl"))
    parser.add_argument(
        "--first-rung",
        type=int,
        default=0,
        help="score from this many episodes on (scoring: ~25 s at 500)",
    )
    parser.add_argument("--plot", type=Path, default=None, help="draw this JSON-lines file and exit")
    args = parser.parse_args()
    if args.plot is not None:
        rows = [json.loads(line) for line in args.plot.read_text().splitlines() if line.strip()]
        plot(rows, args.plot.with_suffix(".png"))
        print(table(rows))
        return
    torch.set_num_threads(1)
    torch._dynamo.config.cache_size_limit = 10_000  # one compiled engine per run; never fall back to eager
    for size in args.sizes:
        for learner in args.learners:
            for layout in args.layouts:
                r = run(size, learner, layout, args.max_seconds, args.first_rung)
                with args.out.open("a") as f:
                    f.write(json.dumps(r) + "\n")
                print(
                    f"size {size} | {learner} | layout {layout} | met {r['met']} | {r['episodes']:,} episodes | "
                    f"{r['train_seconds']:.1f} s | success {r['success']:.1%} | ratio {r['steps_ratio']:.3f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
