"""The coursework report's own figures (Fig 5, Fig 6's CartPole-v0 row, Fig 9) as data."""

from __future__ import annotations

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
# The second "Fig.6" (Task 4): the best model trained on CartPole-v0, one run
FIG6_V0 = {
    "num_envs": 24,
    "episodes": 100_000,
    "lr": 0.003,
    "hidden": 128,
    "wall_time": 424.64,
    "min_reward": 35.3,
    "max_reward": 197.3,
    "mean_reward": 134.481,
    "reward_std": 33.101,
    "mean_overall_loss": 0.7759,
}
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


def notes(matrix: list[dict], selected: dict[str, dict]) -> str:
    """The page's notes: Fig 9 beside our cross-test ``matrix``, the models the report's rule ``selected``, and
    the figures."""
    chosen = "; ".join(f"{env}: " + ", ".join(f"{h} {v}" for h, v in hy.items()) for env, hy in selected.items())
    return "\n".join(
        [
            "## Task 4: Fig 9 beside ours",
            "",
            "```",
            fig9_table(matrix),
            "```",
            "",
            f"Selected by the report's rule: {chosen}.",
            "",
            "![cross-test](coursework_cross_test_rewards.png)",
            "",
            "![sweep](coursework_sweep_metrics_vs_lr.png)",
        ]
    )
