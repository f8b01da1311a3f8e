"""The coursework report's claims as data: one row per claim (id, where, text, the report's number, what is
measured, the rule), and :func:`judge`, which turns rows and measurements into entries.

``measure`` names a measurement of :func:`~pipeline.reproduction.coursework.maze.maze_measurements` or
:func:`~pipeline.reproduction.coursework.a2c.a2c_measurements`; a row whose measurement no run made is not testable.
Both pages (docs/reproduction/maze.md and coursework.md) render these entries, so they cannot disagree.
"""

from __future__ import annotations

from pipeline.algos.tabular_td import REPORT_FIGURES
from pipeline.reproduction.coursework.figures import FIG5, FIG6_V0, FIG9
from pipeline.reproduction.coursework.stated import STATED_ROWS
from pipeline.reproduction.rows import Row, judge

SMOOTHED = "the report's min and max are of smoothed returns (not integers: 37.9), with a window it does not state"
LOSS = "the report's overall loss is on its own code's scale (its loss terms and weights are not published)"
WALL = "a wall time of another machine"
LIMITS = {"CartPole-v0": 200, "CartPole-v1": 500}  # time limits: a return lies in [0, limit], its std in [0, limit/2]


def _maze_rows() -> list[Row]:
    rows = []
    for preset, fig in (("coursework", "Fig 2.1"), ("fig2.2", "Fig 2.2")):
        for size, (steps, reward, seconds) in REPORT_FIGURES[preset].items():
            m, w = f"maze/{preset}/{size}", f"Task 2, {fig}"
            rows += [
                Row(f"{fig}-{size}-steps", w, f"average time steps per episode, size {size}", steps,
                    f"{m}/avg_steps_per_episode", "predict", support=(1, None)),
                Row(f"{fig}-{size}-reward", w, f"average reward per episode, size {size}", reward,
                    f"{m}/avg_reward_per_episode", "predict", support=(None, size * size)),
                Row(f"{fig}-{size}-time", w, f"training time (s), size {size}", seconds, f"{m}/train_seconds",
                    "untestable", f"{WALL} and one agent"),
            ]  # fmt: skip
    return rows


def _run_rows(prefix: str, where: str, label: str, row: dict, id: str, limit: int) -> list[Row]:
    return [
        Row(f"{id}-mean_reward", where, f"mean reward of training ({label})", row["mean_reward"],
            f"{prefix}/mean_reward", "predict", support=(0, limit)),
        Row(f"{id}-reward_std", where, f"reward variance, read as a standard deviation ({label})", row["reward_std"],
            f"{prefix}/reward_std", "predict", "ours: the standard deviation of every training episode's return",
            support=(0, limit / 2)),
        Row(f"{id}-min_reward", where, f"min reward of training ({label})", row["min_reward"],
            f"{prefix}/min_reward", "not_comparable", SMOOTHED),
        Row(f"{id}-max_reward", where, f"max reward of training ({label})", row["max_reward"],
            f"{prefix}/max_reward", "not_comparable", SMOOTHED),
        Row(f"{id}-mean_overall_loss", where, f"mean overall loss ({label})", row["mean_overall_loss"],
            f"{prefix}/mean_overall_loss", "not_comparable", LOSS),
        Row(f"{id}-wall_time", where, f"wall time s ({label})", row["wall_time"], f"{prefix}/wall_time",
            "untestable", WALL),
    ]  # fmt: skip


def _a2c_rows() -> list[Row]:
    rows = []
    for k, row in enumerate(FIG5, 1):
        label = f"{row['num_envs']} envs, lr {row['lr']}, 128 wide, 100,000"
        rows += _run_rows(f"fig5/{k}", "Task 3, Fig 5", label, row, f"Fig5-{k}", LIMITS["CartPole-v1"])
    rows += _run_rows("task4/CartPole-v0", "Task 4, Fig 6 (v0)", "the CartPole-v0 model", FIG6_V0, "Fig6v0", 200)
    for (trained, tested), (ref, *numbers) in FIG9.items():
        where = "Task 3 (100 plays), Fig 9 row 1" if ref == 1 else f"Task 4, Fig 9 row {ref}"
        label = f"A2C-{trained[-2:]} on {tested}"
        for stat, doc in zip(("min", "max", "std", "mean"), numbers, strict=True):
            name = "reward variance (a standard deviation)" if stat == "std" else f"{stat} reward"
            support = (0, LIMITS[tested] / 2 if stat == "std" else LIMITS[tested])  # a return in [0, the limit]
            rows.append(
                Row(
                    f"Fig9-{ref}-{stat}",
                    where,
                    f"{name}, {label}",
                    doc,
                    f"fig9/{ref}/{stat}",
                    "predict",
                    support=support,
                )
            )
    return rows


TREND = "Spearman's rank correlation over the configurations of our CartPole-v1 grid (means over seeds)"
PAIRED = "paired by seed; a t-test of the per-seed differences"
TEXT_ROWS = [
    Row("T1-solvable", "Task 1", "a randomly generated, guaranteed-solvable maze", None, "", "by_construction",
        "pipeline/envs/maze/layout.py's validator refuses a layout whose entrances cannot reach the exit"),
    Row("T2-efficient", "Task 2", "the agent is quite efficient in optimising route even if the maze is scaled",
        1.1, "maze/efficient", "at_most",
        "per seed, the worst greedy policy's exact expected steps over the fewest possible (Fig 2.1 setting); "
        "the 95% interval of their mean must lie under 1.1"),
    Row("T2-stable", "Task 2", "stable scalability: average timesteps stay stable as the maze grows", 2.0,
        "maze/stable", "at_most",
        "per seed, the spread (max / min over sizes) of training steps per episode per cell; its mean's 95% "
        "interval must lie under 2"),
    Row("T2-fig2.2-explodes", "Task 2, Fig 2.2",
        "with alpha 0.01, gamma 0.8 the timesteps increase exponentially at sizes 30/40", 10.0, "maze/explodes",
        "at_least", "per seed, Fig 2.2's average steps over Fig 2.1's, the smaller of sizes 30 and 40; its "
        "mean's 95% interval must lie above 10x"),
    Row("T2-fig2.2-negative", "Task 2, Fig 2.2", "the average rewards are negative at sizes 30/40", -1,
        "maze/negative", "direction", "per seed, the larger of the two average rewards; a t-test against 0"),
    Row("T2-fig2.2-more-steps", "Task 2", "alpha 0.01, gamma 0.8: increased time steps", +1, "maze/more-steps",
        "direction", f"per seed, the mean over sizes of log(Fig 2.2 steps / Fig 2.1 steps); {PAIRED}"),
    Row("T2-fig2.2-lower-reward", "Task 2", "alpha 0.01, gamma 0.8: lower average rewards", -1,
        "maze/lower-reward", "direction",
        f"per seed, the mean over sizes of (Fig 2.2 reward - Fig 2.1 reward) / size^2; {PAIRED}"),
    Row("T2-fig2.2-slower", "Task 2", "alpha 0.01, gamma 0.8: increasing training times", +1, "", "untestable",
        f"{WALL}; ours run a capped, compiled engine"),
    Row("T3-envs-mean", "Task 3", "more environments: sizeable increases in mean reward", +1,
        "grid/num_envs/mean_reward", "trend", TREND),
    Row("T3-envs-max", "Task 3", "more environments: sizeable increases in max reward", +1,
        "grid/num_envs/max_reward", "trend", TREND),
    Row("T3-envs-loss", "Task 3", "more environments: a lower mean overall loss", -1,
        "grid/num_envs/mean_overall_loss", "not_comparable", LOSS),
    Row("T3-lr-max", "Task 3", "a higher learning rate: a higher max reward", +1, "grid/lr/max_reward",
        "not_comparable", SMOOTHED),
    Row("T3-lr-variance", "Task 3", "a higher learning rate: an increase in reward variance", +1,
        "grid/lr/reward_variance", "trend", TREND),
    Row("T3-hidden-max", "Task 3", "a larger hidden layer: the highest max reward", +1, "grid/hidden/max_reward",
        "not_comparable", SMOOTHED),
    Row("T3-hidden-loss", "Task 3", "a larger hidden layer: the lowest mean overall loss", -1,
        "grid/hidden/mean_overall_loss", "not_comparable", LOSS),
    Row("T3-budget-variance", "Task 3", "more episodes: a lower reward variance", -1,
        "grid/episodes/reward_variance", "trend", TREND),
    Row("T3-variance-loss", "Task 3", "reward variance decreases as mean overall loss increases", -1,
        "grid/mean_overall_loss/reward_variance", "not_comparable", LOSS),
    Row("T3-max-mean", "Task 3", "max and mean reward are positively correlated", +1, "grid/max_reward/mean_reward",
        "not_comparable", SMOOTHED),
    Row("T3-rmsprop-variance", "Task 3", "RMSProp clearly stabilised the reward variance (against Adam)", +1,
        "optim/reward_variance", "direction", f"Adam's training reward variance minus RMSprop's, {PAIRED}"),
    Row("T3-rmsprop-max", "Task 3", "with RMSProp the max reward remained very low", +1, "optim/max_reward",
        "not_comparable", SMOOTHED),
    Row("T3-rmsprop-test", "Task 3", "with RMSProp performance was unsatisfying", +1, "optim/test_mean",
        "direction", f"Adam's 100-play test mean minus RMSprop's, {PAIRED}"),
    Row("T4-variance-grows", "Task 4", "reward variance markedly increases as episodes accumulate", +1,
        "task4/CartPole-v1/variance_grows", "direction",
        "per seed of the selected v1 configuration, the variance of the greedy evaluations in the second half "
        "of training minus the first half's; a t-test against 0"),
    Row("T4-v0-beats-v1", "Task 4", "A2C-v0 significantly surpassed A2C-v1 on CartPole-v1", +1,
        "cross/CartPole-v1", "direction", f"the v0-trained model's 100-play mean minus the v1-trained one's, {PAIRED}"),
    Row("T4-v1-under-on-v0", "Task 4", "A2C-v1 on CartPole-v0 clearly underperformed A2C-v0", +1,
        "cross/CartPole-v0", "direction", f"the v0-trained model's 100-play mean minus the v1-trained one's, {PAIRED}"),
    Row("T4-v0-lr-text", "Task 4", "the best CartPole-v0 model has a learning rate of 0.002 (its text)", 0.002,
        "select/CartPole-v0/lr", "exact",
        "the report's own Fig 6 row says 0.003, and its rule (the highest rate after budget, width and envs) "
        "picks 0.003 from its grid: the text and its table disagree", (0.002, 0.002)),
]  # fmt: skip
ROWS: list[Row] = [*_maze_rows(), *_a2c_rows(), *TEXT_ROWS, *STATED_ROWS]


def coursework_claims(measurements: dict[str, dict], budget: str = "full") -> list[dict]:
    """Every row of :data:`ROWS` judged on ``measurements``, marked with ``budget``."""
    return [{**judge(row, measurements.get(row.measure)), "budget": budget} for row in ROWS]
