"""QMaze tabular Q-learning: the recipe's two engines against a plain per-step Python loop.

Same size-40 layout, same hyperparameters (alpha 0.1, gamma 0.9, epsilon 1.0 decayed by 0.999
per finished episode, slip 0.6, cap 10 * size**2 steps), 2,000 episodes each. The plain loop
is the coursework report's shape: one env, one episode after another, a NumPy Q table, one update per step.
The recipe runs B = 100 envs (episodes / 20: every env finishes ~20 episodes), once with the
fused engine (compiled; its one-off compile time is printed apart) and once through the TorchRL
Collector chain. Work is compared per 2,000 completed episodes, and per env step.

    python benchmarks/bench_qmaze.py [--size 40] [--num-envs 100]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from pipeline.algos import tabular_td
from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.run.launch import run_recipe
from pipeline.tabular.dp import maze_model, policy_evaluation, value_iteration


def plain_loop(layout, episodes: int, alpha: float, gamma: float, decay: float, slip: float, seed: int):
    model = MazeModel(layout)
    nxt, rew, term = model.next_state.numpy(), model.reward.numpy(), model.terminal.numpy()
    hits = model.hits_wall.numpy()
    entrances = model.entrances.numpy()
    cap = 10 * model.size**2
    rng = np.random.default_rng(seed)
    Q = np.zeros((model.num_states, 4))
    eps, steps, rewards = 1.0, [], []
    t = time.perf_counter()
    for _ in range(episodes):
        e = entrances[rng.integers(len(entrances))]
        s, total, n = e, 0.0, 0
        while True:
            a = rng.integers(4) if rng.random() < eps else int(Q[s].argmax())
            m = a if rng.random() < slip else (a + rng.integers(1, 4)) % 4
            s2 = nxt[s, m]
            r = -5.0 if (s2 == e and not hits[s, m]) else rew[s, m]
            done = term[s, m]
            target = r if done else r + gamma * Q[s2].max()
            Q[s, a] += alpha * (target - Q[s, a])
            s, total, n = s2, total + r, n + 1
            if done or n >= cap:
                break
        steps.append(n), rewards.append(total)
        eps *= decay
    return time.perf_counter() - t, np.array(steps), np.array(rewards), Q


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--size", type=int, default=40)
    parser.add_argument("--num-envs", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=2000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    layout = prim_maze(args.size, seed=0)
    seconds, steps, rewards, Q = plain_loop(layout, args.episodes, 0.1, 0.9, 0.999, 0.6, seed=0)
    model = maze_model(MazeModel(layout), 0.6)
    V_star, _, _ = value_iteration(model, 0.9)
    entrances = MazeModel(layout).entrances
    idx = torch.arange(len(entrances))
    plain_value = policy_evaluation(model, torch.from_numpy(Q).argmax(-1), 0.9)[idx, entrances].mean().item()
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for engine in ("fused", "collector"):
            # the coursework report's setting: plain Q-learning, alpha 0.1, gamma 0.9, decay 0.999
            cfg = tabular_td.config_for(
                "coursework",
                sizes=(args.size,),
                episodes=args.episodes,
                num_envs=args.num_envs,
                engine=engine,
                out=Path(tmp) / engine,
                overwrite=True,
                progress=False,
            )
            runs[engine] = run_recipe("qmaze_tabular", cfg)["runs"][0]
    plain_sps = steps.sum() / seconds
    print(f"\n## QMaze size {args.size}, {args.episodes} episodes (layout seed 0), B = {args.num_envs} envs")
    print("| run | wall s | steps/episode | env steps/s | greedy value from the start | V* |")
    print("|---|---|---|---|---|---|")
    print(
        f"| plain Python loop, one env, NumPy table | {seconds:.1f} | {steps.mean():.0f} | {plain_sps:,.0f} | "
        f"{plain_value:.3f} | {runs['fused']['optimal_value']:.3f} |"
    )
    names = {"fused": "recipe, fused engine (compiled scan)", "collector": "recipe, TorchRL Collector + TD loss + SGD"}
    for engine, r in runs.items():
        print(
            f"| {names[engine]} | {r['train_seconds']:.1f} | {r['avg_steps_per_episode']:.0f} | "
            f"{r['steps_per_second']:,.0f} | {r['greedy_value']:.3f} | {r['optimal_value']:.3f} |"
        )
    print(f"\nfused engine compile (one-off, not in its wall s): {runs['fused']['compile_seconds']:.1f} s")
    for engine, r in runs.items():
        print(
            f"{engine}: per {args.episodes} episodes {seconds / r['train_seconds']:.1f}x the plain loop, "
            f"per env step {r['steps_per_second'] / plain_sps:.1f}x; greedy success {r['greedy_success_rate']:.1%}, "
            f"gap {r['normalised_gap']:.3f}, expected steps {tabular_td.steps_text(r['greedy_expected_steps'])} "
            f"vs fewest {r['optimal_expected_steps']:.1f}"
        )


if __name__ == "__main__":
    main()
