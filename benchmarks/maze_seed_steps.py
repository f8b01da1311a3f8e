"""Can anything reproduce the coursework report's steps per episode?

(28.5 / 43.9 / 79.3 / 113.8 at sizes 15 / 20 / 30 / 40.)

Prints, per size, over Prim's layouts with seeds 0-4 (exact solvers, no sampling): the shortest
path from the entrances with no slip (the fewest steps any agent can take in the plain Maze) and
the fewest expected steps of the slippery QMaze (slip 0.6). An average over training episodes,
which start with near-random walks, can only lie above the second in a slip-0.6 maze.

    python benchmarks/maze_seed_steps.py
"""

from __future__ import annotations

import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.dp import maze_model, min_expected_steps

SEED_STEPS = {15: 28.5, 20: 43.9, 30: 79.3, 40: 113.8}


def main() -> None:
    torch.set_num_threads(1)
    print(
        "| size | report's avg steps/episode | shortest path, no slip: mean [min, max] over 5 layouts | "
        "fewest expected steps, slip 0.6: mean [min, max] |"
    )
    print("|---|---|---|---|")
    for size, seed_steps in SEED_STEPS.items():
        plain, slippery = [], []
        for layout_seed in range(5):
            maze = MazeModel(prim_maze(size, seed=layout_seed))
            for slip, out in ((1.0, plain), (0.6, slippery)):
                steps, _ = min_expected_steps(maze_model(maze, slip))
                out.append(steps[maze.entrances].mean().item())
        show = lambda xs: f"{sum(xs) / len(xs):.1f} [{min(xs):.1f}, {max(xs):.1f}]"  # noqa: E731
        print(f"| {size} | {seed_steps} | {show(plain)} | {show(slippery)} |")


if __name__ == "__main__":
    main()
