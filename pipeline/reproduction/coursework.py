"""The coursework report's numbers and claims, judged against the summaries of the runs that reproduce them.

Each function takes the ``summary.json`` contents of the recipes that ``recipes/reproduce.py coursework`` ran and
returns claim entries (:func:`pipeline.analysis.claims.claim`). The report's own numbers live here as data (the
maze's Fig 2.1 / 2.2 in :data:`pipeline.algos.tabular.REPORT_FIGURES`, Fig 9 in ``recipes/cross_eval.py``'s
here, :data:`FIG9`).

    >>> FIG5[0]["mean_reward"], FIG5[0]["num_envs"]
    (140.426, 24)
"""

from __future__ import annotations

import math
import statistics

from scipy.stats import spearmanr

from pipeline.analysis.claims import claim, seed_range

# Fig 5: the chosen model (first row) and its neighbours in the report's sort; its "reward_variance" is read as a
# standard deviation (as Fig 9's), its min and max rewards are not integers, so they are of smoothed rewards
FIG5 = [
    {
        "num_envs": 24,
        "episodes": 100_000,
        "lr": 0.003,
        "hidden": 128,
        "wall_time": 423.19,
        "min_reward": 37.9,
        "max_reward": 307.1,
        "mean_reward": 140.426,
        "reward_std": 51.645,
        "mean_overall_loss": 0.5807,
    },
    {
        "num_envs": 24,
        "episodes": 100_000,
        "lr": 0.002,
        "hidden": 128,
        "wall_time": 433.81,
        "min_reward": 28.8,
        "max_reward": 348.3,
        "mean_reward": 161.838,
        "reward_std": 59.924,
        "mean_overall_loss": 0.6337,
    },
    {
        "num_envs": 24,
        "episodes": 100_000,
        "lr": 0.001,
        "hidden": 128,
        "wall_time": 439.60,
        "min_reward": 20.2,
        "max_reward": 319.1,
        "mean_reward": 172.089,
        "reward_std": 56.365,
        "mean_overall_loss": 0.7526,
    },
    {
        "num_envs": 12,
        "episodes": 100_000,
        "lr": 0.003,
        "hidden": 128,
        "wall_time": 325.49,
        "min_reward": 28.1,
        "max_reward": 278.8,
        "mean_reward": 146.047,
        "reward_std": 51.516,
        "mean_overall_loss": 0.8107,
    },
    {
        "num_envs": 12,
        "episodes": 100_000,
        "lr": 0.002,
        "hidden": 128,
        "wall_time": 323.06,
        "min_reward": 29.7,
        "max_reward": 349.5,
        "mean_reward": 141.94,
        "reward_std": 53.722,
        "mean_overall_loss": 0.9016,
    },
]
# The coursework report's Fig 9 (100 plays each): (trained on, tested on) -> (ref, min, max, "reward variance", mean).
# Its "reward variance" is a standard deviation: 75.21 around a mean of 119.95 between 11 and 448 (a variance of
# 75 would be a spread of +-9), so it is printed beside our standard deviation, and our variance beside it.
FIG9 = {
    ("CartPole-v1", "CartPole-v1"): (1, 11.0, 448.0, 75.21, 119.95),
    ("CartPole-v0", "CartPole-v0"): (2, 27.0, 200.0, 46.33, 171.62),
    ("CartPole-v1", "CartPole-v0"): (3, 13.0, 200.0, 56.20, 118.03),
    ("CartPole-v0", "CartPole-v1"): (4, 28.0, 500.0, 138.91, 271.12),
}


def fig9_table(matrix: list[dict]) -> str:
    """The report's Fig 9 rows (its order) with ours beside them: min, max, standard deviation, variance, mean."""
    lines = [
        f"{'ref':>3} {'trained on':<12} {'tested on':<12} {'min':>11} {'max':>11} {'std (its variance)':>20} "
        f"{'variance':>9} {'mean':>15} {'95% CI over seeds':>19}"
    ]
    for m in sorted(matrix, key=lambda m: FIG9[(m["trained_on"], m["tested_on"])][0]):
        ref, lo, hi, sd, mean = FIG9[(m["trained_on"], m["tested_on"])]
        lines.append(
            f"{ref:>3} {m['trained_on']:<12} {m['tested_on']:<12} {m['min']:>5.0f} ({lo:>3.0f}) "
            f"{m['max']:>5.0f} ({hi:>3.0f}) {m['std']:>10.1f} ({sd:>6.2f}) {m['var']:>9.1f} "
            f"{m['mean']:>6.1f} ({mean:>6.2f}) [{m['ci_low']:>7.1f}, {m['ci_high']:>7.1f}]"
        )
    lines.append("ours, with the coursework report's Fig 9 figure in parentheses")
    return "\n".join(lines)


SEED_RANGE = "the range our seeds give"


def _within(id, where, text, document, values, why=""):
    values = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not values:
        return claim(id, where, text, document, None, "untestable", why=why or "no run measured it")
    return claim(
        id,
        where,
        text,
        document,
        statistics.mean(values),
        "within",
        seed_range(values),
        why=(f"{SEED_RANGE} ({len(values)} seed{'s' if len(values) > 1 else ''})" + (f"; {why}" if why else "")),
    )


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
                _within(
                    f"{fig}-{size}-steps",
                    f"Task 2, {fig}",
                    f"average time steps per episode, size {size}",
                    steps,
                    [r["avg_steps_per_episode"] for r in mine],
                    why=cap.lstrip("; "),
                )
            )
            out.append(
                _within(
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


def _rank_corr(rows: list[dict], x: str, y: str) -> float | None:
    xs, ys = [r[x] for r in rows], [r[y] for r in rows]
    if len(set(xs)) < 2 or len(set(ys)) < 2:
        return None
    return float(spearmanr(xs, ys).statistic)


def sweep_claims(table: list[dict], at_report_budget: bool) -> list[dict]:
    """Fig 5's rows against the same configurations of our sweep (``table``: its per-configuration entries, means
    over seeds), then the text's claims about the grid as rank correlations over its configurations."""
    out = []
    for k, row in enumerate(FIG5, 1):
        key = {h: row[h] for h in ("num_envs", "episodes", "lr", "hidden")}
        ours = [e for e in table if all(e[h] == v for h, v in key.items())]
        label = f"{row['num_envs']} envs, lr {row['lr']}, 128 wide, 100,000"
        for metric, ours_metric in (
            ("mean_reward", "mean_reward"),
            ("min_reward", "min_reward"),
            ("max_reward", "max_reward"),
            ("reward_std", "reward_variance"),
            ("mean_overall_loss", "mean_overall_loss"),
        ):
            text = f"{metric.replace('_', ' ')} of training ({label})"
            if not ours or not at_report_budget:
                why = "the grid ran at reduced budgets (--quick): not this row's 100,000 vector steps"
                out.append(claim(f"Fig5-{k}-{metric}", "Task 3, Fig 5", text, row[metric], None, "untestable", why=why))
                continue
            value = ours[0][ours_metric] ** 0.5 if metric == "reward_std" else ours[0][ours_metric]
            why = {
                "reward_std": "ours: the standard deviation of all training episode returns",
                "min_reward": "ours: of raw episode returns; the report's are of smoothed ones (37.9 is no return)",
                "max_reward": "ours: of raw episode returns; the report's of smoothed ones",
                "mean_overall_loss": "A2CLoss's terms; the report's loss scale is its own code's",
            }.get(metric, "")
            out.append(_within(f"Fig5-{k}-{metric}", "Task 3, Fig 5", text, row[metric], [value], why=why))
        out.append(
            claim(
                f"Fig5-{k}-wall_time",
                "Task 3, Fig 5",
                f"wall time s ({label})",
                row["wall_time"],
                ours[0]["wall_time"] if ours and at_report_budget else None,
                "untestable",
                why="a wall time of another machine",
            )
        )
    grid_claims = [
        ("T3-envs-mean", "more environments: sizeable increases in mean reward", "num_envs", "mean_reward", +1),
        ("T3-envs-max", "more environments: sizeable increases in max reward", "num_envs", "max_reward", +1),
        ("T3-lr-max", "a higher learning rate: a higher max reward", "lr", "max_reward", +1),
        ("T3-lr-variance", "a higher learning rate: an increase in reward variance", "lr", "reward_variance", +1),
        ("T3-hidden-max", "a larger hidden layer: the highest max reward", "hidden", "max_reward", +1),
        ("T3-hidden-loss", "a larger hidden layer: the lowest mean overall loss", "hidden", "mean_overall_loss", -1),
        ("T3-budget-variance", "more episodes: a lower reward variance", "episodes", "reward_variance", -1),
        (
            "T3-variance-loss",
            "reward variance decreases as mean overall loss increases",
            "mean_overall_loss",
            "reward_variance",
            -1,
        ),
        ("T3-max-mean", "max and mean reward are positively correlated", "max_reward", "mean_reward", +1),
    ]
    for id, text, x, y, sign in grid_claims:
        out.append(
            claim(
                id,
                "Task 3",
                text,
                sign,
                _rank_corr(table, x, y),
                "sign",
                why=f"the sign of Spearman's rank correlation of {x} and {y} over the {len(table)} "
                "configurations of our grid (means over seeds)",
            )
        )
    return out


def optimizer_claims(adam: list[dict], rmsprop: list[dict]) -> list[dict]:
    """ "RMSProp clearly stabilised the reward variance ... but the max reward also remained very low": the report's
    A2C with Adam and with RMSprop on the same seeds (run summaries)."""
    var = statistics.mean(a["reward_variance"] - r["reward_variance"] for a, r in zip(adam, rmsprop, strict=False))
    top = statistics.mean(a["max_reward"] - r["max_reward"] for a, r in zip(adam, rmsprop, strict=False))
    test = statistics.mean(a["test"]["mean"] - r["test"]["mean"] for a, r in zip(adam, rmsprop, strict=False))
    n = f"{len(adam)} seeds"
    return [
        claim(
            "T3-rmsprop-variance",
            "Task 3",
            "RMSProp clearly stabilised the reward variance (against Adam)",
            +1,
            var,
            "sign",
            why=f"Adam's training reward variance minus RMSprop's, mean over {n}, must be positive",
        ),
        claim(
            "T3-rmsprop-max",
            "Task 3",
            "with RMSProp the max reward remained very low",
            +1,
            top,
            "sign",
            why=f"Adam's max training reward minus RMSprop's, mean over {n}, must be positive",
        ),
        claim(
            "T3-rmsprop-test",
            "Task 3",
            "with RMSProp performance was unsatisfying",
            +1,
            test,
            "sign",
            why=f"Adam's 100-play test mean minus RMSprop's, mean over {n}, must be positive",
        ),
    ]


def cross_claims(cross: dict, fig9: dict) -> list[dict]:
    """Fig 9 (Task 4, and its row 1: Task 3's best model in 100 plays) against the cross-test's per-seed models,
    and the surprise of its text."""
    out = []
    for m in cross["matrix"]:
        ref, lo, hi, sd, mean = fig9[(m["trained_on"], m["tested_on"])]
        where = "Task 3 (100 plays), Fig 9 row 1" if ref == 1 else f"Task 4, Fig 9 row {ref}"
        label = f"A2C-{m['trained_on'][-2:]} on {m['tested_on']}"
        for stat, doc in (("min", lo), ("max", hi), ("std", sd), ("mean", mean)):
            name = "reward variance (a standard deviation)" if stat == "std" else f"{stat} reward"
            out.append(_within(f"Fig9-{ref}-{stat}", where, f"{name}, {label}", doc, [p[stat] for p in m["per_seed"]]))
    comp = {c["tested_on"]: c for c in cross["comparisons"]}
    for env_id, id, text in (
        ("CartPole-v1", "T4-v0-beats-v1", "A2C-v0 significantly surpassed A2C-v1 on CartPole-v1"),
        ("CartPole-v0", "T4-v1-under-on-v0", "A2C-v1 on CartPole-v0 clearly underperformed A2C-v0"),
    ):
        c = comp[env_id]
        out.append(
            claim(
                id,
                "Task 4",
                text,
                +1,
                c["paired_ci_low"],
                "sign",
                why=f"the lower end of the 95% interval of the paired difference v0-trained minus "
                f"v1-trained on {env_id} (over seeds) must be positive",
            )
        )
    return out


def variance_growth_claim(evaluations: list[dict]) -> dict:
    """ "A pattern of reward variance markedly increasing as episodes were accumulated" (Task 4's opening): the spread
    of the greedy evaluations over the second half of training against the first half, for the best model's run."""
    half = len(evaluations) // 2
    if half < 2:
        return claim(
            "T4-variance-grows",
            "Task 4",
            "reward variance markedly increases as episodes accumulate",
            +1,
            None,
            "untestable",
            why="fewer than 4 evaluations in the run",
        )
    first = statistics.pvariance([e["mean"] for e in evaluations[:half]])
    second = statistics.pvariance([e["mean"] for e in evaluations[half:]])
    return claim(
        "T4-variance-grows",
        "Task 4",
        "reward variance markedly increases as episodes accumulate",
        +1,
        second - first,
        "sign",
        why="the variance of the greedy evaluations in the second half of the "
        "chosen v1 model's training minus the first half's must be positive",
    )
