"""Same seed, same numbers: every recipe, run twice in-process from the same seed, writes the same
summary (timings aside)."""

import json

import pytest

from pipeline.run.cli import run_cli
from tests.conftest import load_recipe as recipe

TIMINGS = ("seconds", "wall", "time", "per_hour", "fps", "per_second")
PATHS = ("out", "run_dir", "trial_dir")
CASES = [
    ("rl_basics", ["--episodes", "5"]),
    ("returns_discounting", ["--episodes", "3"]),
    ("policy_comparison", ["--episodes", "2", "--env-id", "CartPole-v0"]),
    ("epsilon_decay", ["--episodes", "12"]),
    ("sample_size", ["--pilot", "6"]),
    ("tune_heuristic", ["--generations", "1", "--population", "3", "--elite", "2", "--episodes", "3"]),
    ("qmaze_tabular", ["--sizes", "7", "--episodes", "30", "--num-envs", "5", "--no-compile", "--fused-steps", "64"]),
    (
        "reinforce_linear",
        [
            "--frames",
            "600",
            "--seeds",
            "1",
            "--batch-episodes",
            "4",
            "--eval-every",
            "300",
            "--eval-episodes",
            "2",
            "--test-episodes",
            "3",
            "--no-progress",
        ],
    ),
    (
        "a2c_cartpole",
        [
            "--frames",
            "1600",
            "--num-envs",
            "4",
            "--eval-every",
            "800",
            "--eval-episodes",
            "2",
            "--test-episodes",
            "3",
            "--hidden",
            "8",
            "--no-progress",
        ],
    ),
]


def without_timings(obj):
    if isinstance(obj, dict):
        return {k: without_timings(v) for k, v in obj.items() if k not in PATHS and not any(t in k for t in TIMINGS)}
    if isinstance(obj, list):
        return [without_timings(v) for v in obj]
    return obj


@pytest.mark.parametrize("name,argv", CASES, ids=[c[0] for c in CASES])
def test_same_seed_same_summary(tmp_path, name, argv):
    config, main = recipe(name)
    summaries = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        run_cli(config, main, [*argv, "--seed", "3", "--out", str(out)])
        summaries.append(without_timings(json.loads((out / "summary.json").read_text())))
    assert summaries[0] == summaries[1]
    assert summaries[0]  # something was compared
