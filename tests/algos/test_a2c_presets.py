"""The coursework preset of A2C and its budget unit, the vector step."""

import json

import pytest

from pipeline.algos import a2c
from pipeline.algos.record import TrainingRecord
from pipeline.run.cli import run_cli
from tests.conftest import load_recipe, run_recipe


def _recipe_defaults():
    load_recipe("a2c_cartpole")
    import sys

    return sys.modules["_recipe_a2c_cartpole"].defaults


def test_the_coursework_preset_resolves_to_the_reports_a2c_and_flags_win():
    seen = []
    run_cli(a2c.Config, seen.append, ["--preset", "coursework"], defaults=_recipe_defaults())
    run_cli(
        a2c.Config,
        seen.append,
        ["--preset", "coursework", "--lr", "0.001", "--env-id", "CartPole-v0"],
        defaults=_recipe_defaults(),
    )
    report, flagged = seen
    assert (report.optimizer, report.lr, report.lr_schedule, report.optim_eps) == ("adam", 0.003, "constant", 1e-8)
    assert (report.hidden, report.shared, report.max_grad_norm, report.num_envs, report.steps) == (
        (128,),
        True,
        0.1,
        24,
        5,
    )
    assert (report.gamma, report.gae_lambda, report.vector_steps, report.early_stop) == (0.99, 1.0, 100_000, 0)
    assert report.preset == "coursework" and a2c.budget_frames(report) == 2_400_000
    assert flagged == a2c.config_for("CartPole-v0", "coursework", lr=0.001) and flagged.optimizer == "adam"
    assert a2c.config_for("CartPole-v1") == a2c.Config()  # the project preset is Config's own defaults


def test_a_vector_step_is_num_envs_frames_in_the_budget_and_the_schedule():
    cfg = a2c.Config(num_envs=24, vector_steps=1000, lr=0.01, lr_horizon=0)
    record = TrainingRecord()
    record.frames = 12_000  # 500 vector steps of 24 envs: half the budget
    assert a2c.budget_frames(cfg) == 24_000 and a2c.lr_at(cfg, record) == pytest.approx(0.005)
    assert not a2c.budget(cfg).spent(record)
    record.frames = 24_000
    assert a2c.budget(cfg).spent(record) and a2c.budget_text(cfg) == "1,000 vector steps (24,000 frames)"
    # the report's arithmetic: 40,000 "episodes" / 5 reward steps = 8,000 updates
    assert a2c.budget_frames(a2c.Config(num_envs=24, vector_steps=40_000)) // (24 * 5) == 8_000


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--preset", "nope"], "--preset must be one of ('project', 'coursework'), got 'nope'"),
        (["--preset", "coursework", "--env-id", "Pendulum-v1"], "'Pendulum-v1' has continuous ones"),
        (["--vector-steps", "10", "--episodes", "5"], "give one budget"),
        (["--vector-steps", "0"], "--vector-steps must be >= 1, got 0"),
    ],
)
def test_bad_presets_and_budgets_are_one_line(tmp_path, argv, message):
    out = tmp_path / "run"
    proc = run_recipe("a2c_cartpole", *argv, "--out", str(out), check=False)
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and message in err[0], proc.stderr
    assert not out.exists()


def test_a_coursework_run_records_its_preset_and_stops_on_vector_steps(tmp_path):
    out = tmp_path / "run"
    run_recipe(
        "a2c_cartpole",
        "--preset",
        "coursework",
        "--vector-steps",
        "100",
        "--eval-every",
        "0",
        "--test-episodes",
        "3",
        "--eval-episodes",
        "2",
        "--no-progress",
        "--out",
        str(out),
    )
    stored = json.loads((out / "config.json").read_text())["config"]
    assert stored["preset"] == "coursework" and stored["vector_steps"] == 100 and stored["optimizer"] == "adam"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == 2400 and summary["updates"] == 20 and summary["preset"] == "coursework"
    assert summary["budget"] == "100 vector steps (2,400 frames)"
