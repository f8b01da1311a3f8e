"""What the maze runs measured (Tasks 1-2), per claim of :mod:`pipeline.reproduction.coursework.table`.

``runs[preset]`` holds one ``summary["runs"]`` list per seed (``qmaze_tabular``'s entries, one per size). Every
measurement keeps one number per seed, so the rules see every seed: seed k of the two presets shares its layout
(the layout comes from ``--seed``), which pairs them.
"""

from __future__ import annotations

import math
import statistics

PRESETS = {"coursework": "Fig 2.1", "fig2.2": "Fig 2.2"}
METRICS = ("avg_steps_per_episode", "avg_reward_per_episode", "train_seconds")
NEVER = 1e6


def _by_size(seed_runs: list[dict]) -> dict[int, dict]:
    return {r["size"]: r for r in seed_runs}


def _cap_note(per_seed: list[dict[int, dict]], size: int) -> str:
    capped = sum(s[size].get("capped_episodes", 0) for s in per_seed if size in s)
    caps = {s[size]["episode_cap"] for s in per_seed if size in s and "episode_cap" in s[size]}
    return f"{capped} of our episodes hit the cap of {min(caps):,} steps" if capped and caps else ""


def maze_measurements(runs: dict[str, list[list[dict]]]) -> dict[str, dict]:
    """``maze/<preset>/<size>/<metric>`` (per-seed values) and the measurements of the Task 2 text's claims."""
    out: dict[str, dict] = {}
    seeds = {p: [_by_size(r) for r in runs.get(p, [])] for p in PRESETS}
    for preset, per_seed in seeds.items():
        for size in sorted({s for runs_ in per_seed for s in runs_}):
            note = _cap_note(per_seed, size)
            for metric in METRICS:
                out[f"maze/{preset}/{size}/{metric}"] = {
                    "values": [s[size][metric] for s in per_seed if size in s],
                    "note": note if metric != "train_seconds" else "ours: the mean over seeds",
                }
    base, slow = seeds["coursework"], seeds["fig2.2"]
    if base:
        # per seed: the worst greedy policy over sizes, in exact expected steps over the fewest possible (a policy
        # that never reaches the exit counts as NEVER times the fewest, which keeps the values finite for JSON)
        worst = [
            max(
                min(r["greedy_expected_steps"] / r["optimal_expected_steps"], NEVER)
                if r["greedy_expected_steps"] and math.isfinite(r["greedy_expected_steps"])
                else NEVER
                for r in s.values()
            )
            for s in base
        ]
        out["maze/efficient"] = {"values": worst}
        # per seed: the spread over sizes of training steps per episode per cell of the maze
        out["maze/stable"] = {
            "values": [
                max(r["avg_steps_per_episode"] / r["size"] ** 2 for r in s.values())
                / min(r["avg_steps_per_episode"] / r["size"] ** 2 for r in s.values())
                for s in base
            ]
        }
    pairs = [(a, b) for a, b in zip(base, slow, strict=False) if a and b]
    big = [(a, b, [s for s in (30, 40) if s in a and s in b]) for a, b in pairs]
    if any(sizes for _, _, sizes in big):
        out["maze/explodes"] = {
            "values": [
                min(b[s]["avg_steps_per_episode"] / a[s]["avg_steps_per_episode"] for s in sizes)
                for a, b, sizes in big
                if sizes
            ]
        }
        out["maze/negative"] = {
            "values": [max(b[s]["avg_reward_per_episode"] for s in sizes) for _, b, sizes in big if sizes]
        }
    if pairs:
        common = [(a, b, sorted(set(a) & set(b))) for a, b in pairs]
        out["maze/more-steps"] = {
            "values": [
                statistics.mean(math.log(b[s]["avg_steps_per_episode"] / a[s]["avg_steps_per_episode"]) for s in sizes)
                for a, b, sizes in common
                if sizes
            ]
        }
        out["maze/lower-reward"] = {
            "values": [
                statistics.mean((b[s]["avg_reward_per_episode"] - a[s]["avg_reward_per_episode"]) / s**2 for s in sizes)
                for a, b, sizes in common
                if sizes
            ]
        }
    return out
