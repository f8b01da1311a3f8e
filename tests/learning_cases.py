"""The default suite's learning tests as data: each one's command and the criterion its summary must meet.

A test runs its case at the recipe's default seed; ``benchmarks/check_learning_tests.py`` runs every case on ten
other seeds and prints the figure and the margin of each, because float results differ between CPUs and act like
another seed: a criterion is kept only if it holds on 10 of 10 seeds (docs/benchmarks.md, "Learning tests").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Case:
    """``python recipes/<recipe>.py *argv *extra --seed S``: ``argv`` sets what is learned, ``extra`` what is
    reported (test plays, no progress bar); ``figure(summary)`` is the number the test bounds, ``holds(figure)`` its
    criterion, ``what`` says both in words."""

    recipe: str
    argv: tuple[str, ...]
    extra: tuple[str, ...]
    figure: Callable[[dict], float]
    holds: Callable[[float], bool]
    what: str


def _maze(summary: dict) -> float:
    """The worse of the two maze aims as one number: the greedy policy's expected steps over the fewest, or
    infinity when it does not reach the exit on at least 99% of its episodes."""
    r = summary["runs"][0]
    return r["steps_ratio"] if r["greedy_success_rate"] > 0.99 else float("inf")


RANDOM_PENDULUM = -1205.5  # uniform random torques on the 10 test seeds (tests/recipes/test_a2c.py measures it)

CASES: dict[str, Case] = {
    "a2c_solves_cartpole": Case(
        "a2c_cartpole",
        (),
        ("--test-episodes", "20", "--no-progress"),
        lambda s: s["test"]["mean"] if s["frames_to_stable_solve"] is not None else float("-inf"),
        lambda x: x >= 475,
        "the default run early-stops solved and its 20-play test mean is >= 475",
    ),
    "a2c_pendulum_improves": Case(
        "a2c_cartpole",
        ("--env-id", "Pendulum-v1", "--frames", "300000", "--lr", "3e-3", "--lr-horizon", "0", "--eval-every", "0"),
        ("--test-episodes", "10", "--no-progress"),
        lambda s: s["test"]["mean"],
        lambda x: x > RANDOM_PENDULUM + 200,
        "300,000 frames at Pendulum's defaults (rate 3e-3 annealed over the budget): the 10-play test mean at least "
        "200 above random torques' (a learner that fails stays at or below random's)",
    ),
    "reinforce_without_baseline_learns": Case(
        "reinforce_linear",
        ("--seeds", "1", "--baseline", "without", "--frames", "30000", "--eval-every", "0"),
        ("--test-episodes", "20", "--no-progress"),
        lambda s: s["runs"][0]["test"]["mean"],
        lambda x: x > 60,
        "30,000 frames: the 20-play test mean above 60 (random: ~22)",
    ),
    "reinforce_with_baseline_learns": Case(
        "reinforce_linear",
        ("--seeds", "1", "--baseline", "with", "--frames", "30000", "--eval-every", "0"),
        ("--test-episodes", "20", "--no-progress"),
        lambda s: s["runs"][0]["test"]["mean"],
        lambda x: x > 60,
        "30,000 frames: the 20-play test mean above 60 (random: ~22)",
    ),
    "maze_solves_size_9": Case(
        "qmaze_tabular",
        ("--sizes", "9", "--episodes", "200", "--num-envs", "20"),
        ("--no-progress",),
        _maze,
        lambda x: x <= 1.1,
        "size 9, 200 episodes: success > 99% and expected steps <= 1.1 x the fewest",
    ),
}


def _gap(summary: dict) -> float:
    """The greedy policy's normalised value gap to the optimum, or infinity below 99% success."""
    r = summary["runs"][0]
    return r["normalised_gap"] if r["greedy_success_rate"] > 0.99 else float("inf")


# The maze on the TorchRL chain and on the eager engine, with a count bonus and the coursework's epsilon (the solve
# preset's 0.5 relies on 20 x size episodes). Without Dyna's planning, Double Q and SARSA need more episodes (at 60
# they missed on 3 and 2 of 10 seeds); SARSA learns the value of its exploring policy: a looser gap
for name, extra, episodes, gap in (
    ("collector_dyna", ("--engine", "collector", "--planning", "2"), 60, 0.05),
    ("eager_dyna", ("--engine", "fused", "--planning", "2", "--compile", "off"), 60, 0.05),
    ("collector_double_q", ("--engine", "collector", "--rule", "double_q", "--planning", "0"), 200, 0.05),
    ("collector_sarsa", ("--engine", "collector", "--rule", "sarsa", "--planning", "0"), 200, 0.2),
):
    CASES[f"maze_{name}"] = Case(
        "qmaze_tabular",
        ("--sizes", "7", "--episodes", str(episodes), "--num-envs", "6", "--bonus", "0.5", "--eps-init", "1.0", *extra),
        ("--no-progress",),
        _gap,
        lambda x, gap=gap: x < gap,
        f"size 7, {episodes} episodes: success > 99% and a normalised value gap below {gap}",
    )
CASES["dqn_learns"] = Case(
    "dqn_cartpole",
    (
        *("--frames", "8192", "--hidden", "64", "64", "--eval-every", "0", "--num-envs", "8"),
        *("--frames-per-batch", "256", "--gradient-steps", "32", "--batch-size", "256"),
        *("--target-update-interval", "32", "--exploration-frames", "16000", "--learning-starts", "1000"),
        *("--lr-schedule", "constant"),
    ),
    ("--test-episodes", "20", "--no-progress"),
    lambda s: s["test"]["mean"],
    lambda x: x >= 60,
    "8,192 frames, a 64 x 64 network, its settings pinned: the 20-play test mean at least 60 (random: ~22)",
)
CASES["frozenlake_optimum"] = Case(
    "qmaze_tabular",
    ("--env-id", "FrozenLake-v1", "--episodes", "2000"),
    ("--no-progress",),
    lambda s: s["runs"][0]["normalised_gap"]
    if s["runs"][0]["greedy_success_rate"] >= s["runs"][0]["optimal_success"] - 0.08
    else float("inf"),
    lambda x: x <= 0.05,
    "2,000 episodes (the preset's toy-text budget): a normalised gap <= 0.05 and success within 0.08 of the optimum's",
)
