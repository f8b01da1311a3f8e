"""The solve preset's learner x maze size, on layouts no test uses, judged exactly at the objective's gamma.

For every (size, learner, layout) one run of the fused engine (B = 100 agents unless the learner or ``--agents``
says, alpha 0.1, epsilon the learner's x 0.999 per episode, move_prob 0.6, cap 10 * size**2) on
``prim_maze(size, layout)``; its greedy policy is scored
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
import math
import resource
import time
from pathlib import Path

import torch

from pipeline.algos.tabular_td.presets import PRESETS
from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import manhattan_bound, prim_maze
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import episode_statistics, judge_steps, score_policy, solve_optimum

SOLVE = PRESETS["solve"]
# name: (gamma, initial value: "max" = the largest reward, planning, initial epsilon, sweeps[, replay[, agents[,
# solve_every]]])
LEARNERS = {
    "Dyna-Q n=8, optimistic, gamma 1 (solve preset)": (1.0, "max", SOLVE["planning"], SOLVE["eps_init"], 0),
    "Dyna-Q n=8, optimistic, gamma 1, epsilon 1.0 (solve preset before)": (1.0, "max", 8, 1.0, 0),
    "Dyna-Q n=8, optimistic, gamma 0.99 (the old preset)": (0.99, "max", 8, 1.0, 0),
    "Dyna sweeps m=32, optimistic, gamma 1": (1.0, "max", 0, SOLVE["eps_init"], 32),
    "Dyna sweeps m=8, optimistic, gamma 1": (1.0, "max", 0, SOLVE["eps_init"], 8),
    # optimistic to an admissible bound, as A*'s heuristic: no path from s is shorter than its Manhattan distance d
    # to the exit, so Q*(s, a) <= size^2 - (d - 1); the learner knows the exit's cell and the grid, not the walls
    "Dyna-Q n=8, optimistic to the Manhattan bound, gamma 1": (1.0, "manhattan", 8, SOLVE["eps_init"], 0),
    # the first planning update of each agent's step replays its path of the call backward (TabularEngine(replay))
    "Dyna-Q n=8, backward replay, optimistic to the Manhattan bound, gamma 1": (
        1.0,
        "manhattan",
        8,
        SOLVE["eps_init"],
        0,
        True,
    ),
    # the same with 400 agents: as many frames to the aims at 200 as 100 agents, at ~1.5x the frames a second
    "Dyna-Q n=8, backward replay, Manhattan bound, 400 agents, gamma 1": (
        1.0,
        "manhattan",
        8,
        SOLVE["eps_init"],
        0,
        True,
        400,
    ),
    # the same, the table set to the learned model's exact optimum every 8 blocks (TabularEngine(solve_every)): the
    # solve preset's learner since issue 36's third part with 100 agents, and with 400
    "Dyna-Q n=8, backward replay, Manhattan bound, model solved every 8 blocks, gamma 1": (
        1.0,
        "manhattan",
        8,
        SOLVE["eps_init"],
        0,
        True,
        100,
        SOLVE["solve_every"],
    ),
    "Dyna-Q n=8, backward replay, Manhattan bound, model solved every 8 blocks, 400 agents, gamma 1": (
        1.0,
        "manhattan",
        8,
        SOLVE["eps_init"],
        0,
        True,
        400,
        SOLVE["solve_every"],
    ),
    "Dyna-Q n=2, optimistic, gamma 1": (1.0, "max", 2, SOLVE["eps_init"], 0),
    "Dyna-Q n=4, optimistic, gamma 1": (1.0, "max", 4, SOLVE["eps_init"], 0),
}
LAYOUTS = (1000, 1001, 1002, 1003, 1004)  # no test, doc or study uses these seeds
LADDER = (50, 100, 200, 300, 500, 700, 1000, 1500, 2000, 3000, 4000, 6000, 8000, 10000, 15000, 20000)
AIMS = (0.99, 1.05)  # success within the cap, expected steps over the fewest


def decided(mdp, opt):
    """The judge's early stop: the chain's exact bounds already say the aims are met (at their worst ends) or
    cannot be (at their best), so iterating on to the work limit (minutes at 400-500) changes no verdict."""

    def stop(success: float, length: float, alive: float, n: int) -> bool:
        most = (length + alive * (mdp.max_steps - n)) / opt.optimal_expected_steps
        met = success >= AIMS[0] and most <= AIMS[1]
        return met or length / opt.optimal_expected_steps > AIMS[1] or success + alive < AIMS[0]

    return stop


def gated_ladder(engine, mdp, opt, gamma: float, rungs, max_seconds: float):
    """Train ``engine`` rung by rung (episodes), yielding ``(training seconds, frames, exact scores or None, a lower
    bound on the capped steps ratio)`` at each rung reached. The capped judge iterates the chain up to the cap
    (10 x size^2 steps: an hour at 500 for a policy that still loops), so each rung first iterates it for twice the
    aim's steps only: ``E[min(T, c)] <= E[min(T, cap)]`` for ``c <= cap``, so if that already exceeds the aim
    (1.05x the fewest), the aims are certainly not met and the full judge is skipped (``None``); otherwise the
    policy is judged exactly. Stops at the first judged rung that meets the aims, or after the last."""
    train, frames = 0.0, 0
    aim_steps = AIMS[1] * opt.optimal_expected_steps
    for rung in rungs:
        t = time.perf_counter()
        while engine.finished < rung and train + time.perf_counter() - t < max_seconds:
            frames += int(engine.run_call(rung)["frames"])
        train += time.perf_counter() - t
        policy = engine.table.argmax(-1)
        _, short = episode_statistics(mdp, policy, steps=2 * math.ceil(aim_steps))
        bound = short / opt.optimal_expected_steps
        print(f"  {engine.finished:,} episodes, {train:.1f} s: steps ratio >= {bound:.3f}", flush=True)
        # the recipe's judge: past judge_steps (100,000 at 300-500) of the chain, exact bounds (a tail that loops
        # would otherwise be iterated to the cap: 40 minutes at 400)
        work = judge_steps(mdp, opt)
        judged = short <= aim_steps
        scores = score_policy(mdp, opt, policy, gamma, work=work, stop=decided(mdp, opt)) if judged else None
        yield train, frames, scores, bound
        if train >= max_seconds:
            return


def run(size: int, learner: str, layout: int, max_seconds: float, first_rung: int = 0, agents: int = 0) -> dict:
    t = time.perf_counter()
    layout_grid = prim_maze(size, seed=layout)
    mdp = FiniteMDP.from_maze(MazeModel(layout_grid), 0.6, 10 * size * size)
    gamma, init, planning, eps_init, sweeps, *extra = LEARNERS[learner]
    replay = bool(extra[0]) if extra else False
    agents = agents or (extra[1] if len(extra) > 1 else 100)  # --agents overrides the learner's
    solve_every = extra[2] if len(extra) > 2 else 0
    opt = solve_optimum(mdp, gamma)
    solve_s = time.perf_counter() - t
    if init == "manhattan":  # the recipe's --optimism manhattan (pipeline.algos.tabular_td.initial_table)
        table = manhattan_bound(layout_grid, float(mdp.reward.max()))[:, None].expand(mdp.num_states, 4).contiguous()
    else:
        table = torch.full((mdp.num_states, 4), float(mdp.reward.max()) if init == "max" else init)
    engine = TabularEngine(
        mdp,
        table,
        num_envs=agents,
        alpha=0.1,
        gamma=gamma,
        planning=planning,
        sweeps=sweeps,
        replay=replay,
        solve_every=solve_every,
        eps_init=eps_init,
        seed=layout,
        steps_per_call=256,
    )
    compile_s = engine.compile_now()
    row: dict = {}
    for train, frames, s, bound in gated_ladder(
        engine, mdp, opt, gamma, [r for r in LADDER if r >= first_rung], max_seconds
    ):
        row = {
            "size": size,
            "learner": learner,
            "layout": layout,
            "episodes": engine.finished,
            "agents": agents,
            "train_seconds": train,
            "frames": frames,
            # not judged in full: the aims are certainly not met (the ratio is at least ``steps_ratio_at_least``)
            "success": None if s is None else s["greedy_success_rate"],
            "steps_ratio": None if s is None else s["steps_ratio"],
            "expected_steps": None if s is None else s["greedy_expected_steps"],
            "steps_ratio_at_least": bound,
            "fewest": opt.optimal_expected_steps,
            "vstar_greedy_steps": opt.vstar_greedy_expected_steps,
            "compile_seconds": compile_s,
            "solver_seconds": solve_s,
            # the process's peak so far: run one size per invocation for a size's own peak
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        }
        # with bounds, met only if the aims hold at their worst ends: the least success, the most expected steps
        row["bounds"] = None if s is None else s["bounds"]
        most = row["bounds"]["steps_ratio"][1] if row["bounds"] else row["steps_ratio"]
        row["met"] = s is not None and bool(row["success"] >= AIMS[0] and most <= AIMS[1])
        if row["met"]:
            break
    return row


def ratio_of(r: dict) -> str:
    return f"{r['steps_ratio']:.3f}" if r["steps_ratio"] is not None else f">= {r['steps_ratio_at_least']:.3f}"


def worst_success(rs: list[dict]) -> str:
    judged = [r["success"] for r in rs if r["success"] is not None]
    return (f"{min(judged):.1%}" if judged else "-") + (" (some not judged)" if len(judged) < len(rs) else "")


def worst_ratio(rs: list[dict]) -> str:
    return ratio_of(max(rs, key=lambda r: r["steps_ratio"] or r["steps_ratio_at_least"]))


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
                f"{worst_success(rs)} | {worst_ratio(rs)} | "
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
        a.plot(xs, [r["steps_ratio"] or r["steps_ratio_at_least"] for r in rs], "o", alpha=0.7, label=learner)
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
    parser.add_argument("--agents", type=int, default=0, help="agents B instead of the learner's (0: its own)")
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
                r = run(size, learner, layout, args.max_seconds, args.first_rung, args.agents)
                with args.out.open("a") as f:
                    f.write(json.dumps(r) + "\n")
                print(
                    f"size {size} | {learner} | layout {layout} | met {r['met']} | {r['episodes']:,} episodes | "
                    f"{r['train_seconds']:.1f} s | success {worst_success([r])} | ratio {ratio_of(r)}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
