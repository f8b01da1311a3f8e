"""What the A2C runs measured (Tasks 3-4), per claim of :mod:`pipeline.reproduction.coursework.table`.

Inputs are run summaries (``a2c_cartpole``'s ``summary.json``): ``fig5[k]`` the seeds of Fig 5's row k, ``task4[env]``
the seeds of the configuration the report's rule selects on that env, ``adam`` / ``rmsprop`` the optimiser pair
(paired by seed), ``table`` the CartPole-v1 sweep's per-configuration table (means over its seeds), ``cross`` a
``cross_eval`` summary (its ``per_seed`` rows are paired by seed index) and ``selected`` the hypers each sweep's
report rule chose.
"""

from __future__ import annotations

import statistics

from pipeline.reproduction.coursework.figures import FIG5, FIG9

RUN_METRICS = ("mean_reward", "min_reward", "max_reward", "reward_std", "mean_overall_loss", "wall_time")
LIMITS = {"CartPole-v0": 200, "CartPole-v1": 500}  # the step limits, so the plays that reach them
GRID = ("num_envs", "episodes", "lr", "hidden", "mean_reward", "max_reward", "reward_variance", "mean_overall_loss")


def run_metric(summary: dict, metric: str) -> float:
    """One run's flat metric; ``reward_std`` is the standard deviation of its training episode returns."""
    return summary["reward_variance"] ** 0.5 if metric == "reward_std" else summary[metric]


def _runs(prefix: str, runs: list[dict]) -> dict[str, dict]:
    return {f"{prefix}/{m}": {"values": [run_metric(s, m) for s in runs]} for m in RUN_METRICS if runs}


def _variance_growth(summary: dict) -> float | None:
    """The variance of the greedy evaluations in the second half of a run minus the first half's."""
    evals = [e["mean"] for e in summary.get("evaluations", [])]
    half = len(evals) // 2
    return None if half < 2 else statistics.pvariance(evals[half:]) - statistics.pvariance(evals[:half])


def _paired(adam: list[dict], rmsprop: list[dict], get) -> list[float]:
    return [get(a) - get(r) for a, r in zip(adam, rmsprop, strict=False)]


def a2c_measurements(
    fig5: dict[int, list[dict]] | None = None,
    task4: dict[str, list[dict]] | None = None,
    adam: list[dict] | None = None,
    rmsprop: list[dict] | None = None,
    table: list[dict] | None = None,
    cross: dict | None = None,
    selected: dict[str, dict] | None = None,
) -> dict[str, dict]:
    out: dict[str, dict] = {"fig5/budget": {"measured": FIG5[0]["episodes"]}}
    for k, runs in (fig5 or {}).items():
        out.update(_runs(f"fig5/{k}", runs))
    for env_id, runs in (task4 or {}).items():
        out.update(_runs(f"task4/{env_id}", runs))
        growth = [g for g in map(_variance_growth, runs) if g is not None]
        if growth:
            out[f"task4/{env_id}/variance_grows"] = {"values": growth}
    if adam and rmsprop:
        out["optim/reward_variance"] = {"values": _paired(adam, rmsprop, lambda s: s["reward_variance"])}
        out["optim/max_reward"] = {"values": _paired(adam, rmsprop, lambda s: s["max_reward"])}
        out["optim/test_mean"] = {"values": _paired(adam, rmsprop, lambda s: s["test"]["mean"])}
    if table:
        out["grid/configurations"] = {"measured": len(table)}
        for x in GRID:
            for y in GRID:
                out[f"grid/{x}/{y}"] = {"x": [e[x] for e in table], "y": [e[y] for e in table]}
    if cross:
        per = {(m["trained_on"], m["tested_on"]): m["per_seed"] for m in cross["matrix"]}
        for key, (ref, *_) in FIG9.items():
            for stat in ("min", "max", "std", "mean"):
                out[f"fig9/{ref}/{stat}"] = {"values": [p[stat] for p in per.get(key, [])]}
        for key, (ref, *_) in FIG9.items():  # counts of the plays, as the report's prose gives them
            plays = [p["returns"] for p in per.get(key, []) if "returns" in p]
            if plays:
                out[f"fig9/{ref}/at_limit"] = {"values": [sum(x >= LIMITS[key[1]] for x in r) for r in plays]}
                out[f"fig9/{ref}/above_300"] = {"values": [sum(x > 300 for x in r) for r in plays]}
                out[f"fig9/{ref}/in_100_200"] = {"values": [sum(100 <= x <= 200 for x in r) / len(r) for r in plays]}
        for env_id in ("CartPole-v0", "CartPole-v1"):
            v0, v1 = per.get(("CartPole-v0", env_id), []), per.get(("CartPole-v1", env_id), [])
            out[f"cross/{env_id}"] = {"values": [a["mean"] - b["mean"] for a, b in zip(v0, v1, strict=False)]}
    for env_id, hypers in (selected or {}).items():
        for h, v in hypers.items():
            out[f"select/{env_id}/{h}"] = {"measured": v}
    return out
