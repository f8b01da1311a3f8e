"""What training budget reaches the maze's three quality aims, per size and discount?

The aims (issue 5), for the greedy policy of the learned table: normalised value gap
``(V* - V_greedy) / (V* - V_random)`` from the start below 0.05, greedy success rate of at least
99%, and expected steps to the exit within 10% of the fewest possible. One fused Q-learning run
per (size, gamma) with the recipe's other defaults (B = 100, alpha 0.1, epsilon 1.0 x 0.999 per
episode, slip 0.6, cap 10 * size**2); the table is scored exactly at every budget of the ladder,
and the ladder stops at the first budget that meets all three. ``--seeds`` repeats it on other
layouts (``prim_maze(size, seed)``), each trained from its own seed. Learning stops at each rung
while the agents keep walking, so a rung's figures depend on the rungs before it.

Also printed per (size, gamma), from the exact solvers: the expected steps of ``V*``'s own greedy
policy and the value gap of the fewest-steps policy — whether the three aims can hold together.

    python benchmarks/study_qmaze_budget.py [--sizes 40 60 100] [--gammas 0.9 0.99] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "recipes"))
import qmaze_tabular as recipe  # noqa: E402

from pipeline.envs.maze import MazeModel  # noqa: E402
from pipeline.envs.maze_layout import prim_maze  # noqa: E402
from pipeline.tabular.engine import FusedQLearning  # noqa: E402
from pipeline.modules.qtable import q_value_module  # noqa: E402
from pipeline.tabular.dp import maze_model  # noqa: E402


def meets_aims(success: float, gap: float, steps, fewest: float) -> bool:
    return success >= 0.99 and gap < 0.05 and steps is not None and steps <= 1.1 * fewest


def study(size: int, gamma: float, budgets: list[int], num_envs: int, seed: int, eps_decay: float = 0.999,
          eps_end: float = 0.0) -> list[dict]:
    cfg = recipe.Config(sizes=(size,), gamma=gamma, num_envs=num_envs, seed=seed, eps_decay=eps_decay, eps_end=eps_end)
    layout = prim_maze(size, seed=seed)
    maze = MazeModel(layout)
    model = maze_model(maze, cfg.slip)
    t0 = time.perf_counter()
    opt = recipe.solve_optimum(model, maze.entrances, gamma)
    exact_s = time.perf_counter() - t0
    steps_star = opt.vstar_greedy_expected_steps
    print(f"\nsize {size}, gamma {gamma}, epsilon x {eps_decay} per episode, floor {eps_end}, seed {seed}: "
          f"V* {opt.optimal_value:.3f}, V random {opt.random_value:.3f}; "
          f"fewest expected steps {opt.optimal_expected_steps:.1f} (that policy's gap {opt.fewest_steps_policy_gap:.3f}); "
          f"V*'s greedy policy needs {steps_star:,.1f} expected steps (exact solvers {exact_s:.1f} s)", flush=True)
    print("| size | gamma | episodes | env steps | train s | greedy success | gap | E[steps] greedy / fewest | all three |")
    print("|---|---|---|---|---|---|---|---|---|", flush=True)
    qmodule = q_value_module(maze.num_states, 4)
    engine = FusedQLearning(maze, qmodule.module.tables.data[0], num_envs=num_envs, alpha=cfg.alpha, gamma=gamma,
                            slip=cfg.slip, max_steps=cfg.max_steps_factor * size * size, eps_init=cfg.eps_init,
                            eps_end=cfg.eps_end, decay=cfg.eps_decay, seed=seed, steps_per_call=cfg.fused_steps)
    engine.compile_now()
    rows, frames, train_s = [], 0, 0.0
    for budget in budgets:
        t = time.perf_counter()
        while engine.finished < budget:
            frames += int(engine.run_call(budget)["frames"])
        train_s += time.perf_counter() - t
        success = engine.evaluate_greedy(cfg.eval_episodes, seed=seed + 1)["success"].float().mean().item()
        score = recipe.score_policy(model, maze.entrances, opt, qmodule.module.values.argmax(-1), gamma)
        steps = score["greedy_expected_steps"]
        ok = meets_aims(success, score["normalised_gap"], steps, opt.optimal_expected_steps)
        shown = f"{steps:,.1f}" if steps is not None else "inf"
        print(f"| {size} | {gamma} | {engine.finished:,} | {frames:,} | {train_s:.1f} | {success:.1%} | "
              f"{score['normalised_gap']:.3f} | {shown} / {opt.optimal_expected_steps:.1f} | {'yes' if ok else 'no'} |",
              flush=True)
        rows.append({"size": size, "gamma": gamma, "episodes": engine.finished, "ok": ok})
        if ok:
            break
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 60, 100])
    parser.add_argument("--gammas", type=float, nargs="+", default=[0.9, 0.99])
    parser.add_argument("--budgets", type=int, nargs="+", default=[2000, 5000, 10000, 20000, 50000])
    parser.add_argument("--num-envs", type=int, default=100)
    parser.add_argument("--eps-decay", type=float, default=0.999)
    parser.add_argument("--eps-end", type=float, default=0.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="layout and training seeds, one run each")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for size in args.sizes:
        for gamma in args.gammas:
            first = {}
            for seed in args.seeds:
                rows = study(size, gamma, sorted(args.budgets), args.num_envs, seed, args.eps_decay, args.eps_end)
                first[seed] = next((r["episodes"] for r in rows if r["ok"]), None)
            print(f"\nsize {size}, gamma {gamma}: first budget meeting all three, per seed: "
                  + ", ".join(f"seed {s}: {'none in the ladder' if e is None else f'{e:,}'}" for s, e in first.items()))


if __name__ == "__main__":
    main()
