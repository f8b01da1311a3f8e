"""Same seed, same numbers: every recipe, run twice in-process from the same seed, writes the same
summary (timings aside), and another seed writes another; the main job also across two processes."""

import json

import pytest

from pipeline.run.cli import run_cli
from tests.conftest import load_recipe as recipe
from tests.conftest import read_json, run_recipe

TIMINGS = ("seconds", "wall", "time", "per_hour", "fps", "per_second")
PATHS = ("out", "run_dir", "trial_dir")
CASES = [
    ("rl_basics", ["--episodes", "5"]),
    ("returns_discounting", ["--episodes", "3"]),
    ("policy_comparison", ["--episodes", "2", "--env-id", "CartPole-v0"]),
    ("epsilon_decay", ["--episodes", "12"]),
    ("sample_size", ["--pilot", "6"]),
    ("tune_heuristic", ["--generations", "1", "--population", "3", "--elite", "2", "--episodes", "3"]),
    (
        "qmaze_tabular",
        ["--sizes", "7", "--episodes", "30", "--num-envs", "5", "--compile", "off", "--fused-steps", "64"],
    ),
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
            "--cpus",
            "1",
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


# sample_size's pilot and confirmation episodes come from --eval-seed; --seed alone leaves its summary as it was
OTHER_SEEDS = {"sample_size": ["--eval-seed", "1"]}


def without_timings(obj):
    if isinstance(obj, dict):
        return {k: without_timings(v) for k, v in obj.items() if k not in PATHS and not any(t in k for t in TIMINGS)}
    if isinstance(obj, list):
        return [without_timings(v) for v in obj]
    return obj


@pytest.mark.parametrize("name,argv", CASES, ids=[c[0] for c in CASES])
def test_same_seed_same_summary_another_seed_another(tmp_path, name, argv):
    config, main = recipe(name)
    summaries = []
    for k, seed in enumerate((3, 3, 4)):
        out = tmp_path / f"run{k}"
        run_cli(
            config,
            main,
            [*argv, "--seed", str(seed), *(OTHER_SEEDS.get(name, []) if k == 2 else []), "--out", str(out)],
        )
        summaries.append(without_timings(json.loads((out / "summary.json").read_text())))
    assert summaries[0] == summaries[1]
    assert summaries[0]  # something was compared
    assert summaries[2] != summaries[0]  # the seed reaches the numbers


def test_same_seed_same_summary_in_another_process(tmp_path):
    """The main job in a fresh interpreter (its own imports, hash seed and RNG states) and in this one."""
    argv = dict(CASES)["a2c_cartpole"]
    run_recipe("a2c_cartpole", *argv, "--seed", "3", "--out", str(tmp_path / "sub"), in_process=False)
    run_recipe("a2c_cartpole", *argv, "--seed", "3", "--out", str(tmp_path / "here"))
    sub, here = (without_timings(read_json(tmp_path / d / "summary.json")) for d in ("sub", "here"))
    assert sub == here and sub  # another seed differs: test_same_seed_same_summary_another_seed_another
