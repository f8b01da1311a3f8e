"""The coursework report's maze claims (Fig 2.1, Fig 2.2 and its text), judged on the runs' summaries."""

from __future__ import annotations

import math
import statistics

from pipeline.analysis.claims import claim
from pipeline.reproduction.coursework.figures import within_seed_range


def maze_claims(runs: dict[str, list[dict]], figures: dict[str, dict]) -> list[dict]:
    """Fig 2.1 (preset ``coursework``) and Fig 2.2 (``fig2.2``): per size, the report's average steps and reward
    per episode against the range over our seeds (its training time: not testable, another machine); then the
    claims of its text. ``runs[preset]``: one ``summary["runs"]`` list per seed."""
    out = []
    for preset, fig in (("coursework", "Fig 2.1"), ("fig2.2", "Fig 2.2")):
        per_seed = runs.get(preset, [])
        for size, (steps, reward, seconds) in figures[preset].items():
            mine = [r for seed_runs in per_seed for r in seed_runs if r["size"] == size]
            capped = sum(r.get("capped_episodes", 0) for r in mine)
            cap = f"; {capped} of our episodes hit the cap of {mine[0]['episode_cap']:,} steps" if capped else ""
            out.append(
                within_seed_range(
                    f"{fig}-{size}-steps",
                    f"Task 2, {fig}",
                    f"average time steps per episode, size {size}",
                    steps,
                    [r["avg_steps_per_episode"] for r in mine],
                    why=cap.lstrip("; "),
                )
            )
            out.append(
                within_seed_range(
                    f"{fig}-{size}-reward",
                    f"Task 2, {fig}",
                    f"average reward per episode, size {size}",
                    reward,
                    [r["avg_reward_per_episode"] for r in mine],
                    why=cap.lstrip("; "),
                )
            )
            out.append(
                claim(
                    f"{fig}-{size}-time",
                    f"Task 2, {fig}",
                    f"training time (s), size {size}",
                    seconds,
                    statistics.mean(r["train_seconds"] for r in mine) if mine else None,
                    "untestable",
                    why="a wall time of another machine and one agent; ours: the mean over seeds",
                )
            )
    fig21 = [r for seed_runs in runs.get("coursework", []) for r in seed_runs]
    if fig21:
        ratios = [
            r["greedy_expected_steps"] / r["optimal_expected_steps"] if r["greedy_expected_steps"] else math.inf
            for r in fig21
        ]
        out.append(
            claim(
                "T2-efficient",
                "Task 2",
                "the agent is quite efficient in optimising route even if the maze is scaled (Fig 2.1 setting)",
                1.1,
                max(ratios),
                "at_most",
                why="the worst greedy policy's exact expected steps over the fewest possible, over sizes and "
                "seeds, must be at most 1.1",
            )
        )
        by_size: dict[int, list[float]] = {}
        for r in fig21:
            by_size.setdefault(r["size"], []).append(r["avg_steps_per_episode"] / r["size"] ** 2)
        sizes = sorted(by_size)
        per_cell = [statistics.mean(by_size[s]) for s in sizes]
        out.append(
            claim(
                "T2-stable",
                "Task 2",
                "stable scalability: average timesteps stay stable as the maze grows",
                2.0,
                max(per_cell) / min(per_cell),
                "at_most",
                why=f"training steps per episode per cell of the maze (sizes {sizes}) may vary by at most 2x",
            )
        )
        solvable = sum(math.isfinite(r["optimal_expected_steps"]) for r in fig21) / len(fig21)
        out.append(
            claim(
                "T1-solvable",
                "Task 1",
                "a randomly generated, guaranteed-solvable maze",
                1.0,
                solvable,
                "at_least",
                why="the share of generated mazes (every size and seed) from whose entrances some "
                "policy reaches the exit in finite expected steps (value iteration)",
            )
        )
    fig22 = {r["size"]: r for seed_runs in runs.get("fig2.2", []) for r in seed_runs}
    base = {r["size"]: r for r in fig21}
    big = [s for s in (30, 40) if s in fig22 and s in base]
    if big:
        growth = min(fig22[s]["avg_steps_per_episode"] / base[s]["avg_steps_per_episode"] for s in big)
        out.append(
            claim(
                "T2-fig2.2-explodes",
                "Task 2, Fig 2.2",
                "with alpha 0.01, gamma 0.8 the timesteps increase exponentially at sizes 30/40",
                10.0,
                growth,
                "at_least",
                why="our Fig 2.2 average steps per episode over our Fig 2.1's, smaller of sizes 30 and 40, "
                "must be at least 10x",
            )
        )
        out.append(
            claim(
                "T2-fig2.2-negative",
                "Task 2, Fig 2.2",
                "the average rewards are negative at sizes 30/40",
                -1,
                max(fig22[s]["avg_reward_per_episode"] for s in big),
                "sign",
                why="the larger of our two average rewards must be negative",
            )
        )
    return out
