"""Bad command lines, every recipe: exit status 2, one line on stderr, nothing written.

In-process through each recipe's command-line entry point (``run_cli(Config, main, argv)``), so the
matrix costs no subprocess imports. The recipe scripts are loaded by path (they are scripts, not modules).
"""

import pytest

from pipeline.run.cli import run_cli
from tests.conftest import load_recipe as recipe

CASES = [
    # the main job
    ("a2c_cartpole", ["--lr", "3"]),
    ("a2c_cartpole", ["--lr", "nan"]),
    ("a2c_cartpole", ["--optimizer", "sgd"]),
    ("a2c_cartpole", ["--max-grad-norm", "nan"]),
    ("a2c_cartpole", ["--entropy-coef", "nan"]),
    ("a2c_cartpole", ["--optim-eps", "nan"]),
    ("a2c_cartpole", ["--critic-coef", "-1"]),
    ("a2c_cartpole", ["--seed", "99999999999999999999999"]),
    ("a2c_cartpole", ["--seed", "-1"]),
    ("a2c_cartpole", ["--backend", "bogus"]),
    ("a2c_cartpole", ["--backend", "torch", "--env-id", "Acrobot-v1"]),
    ("a2c_cartpole", ["--env-id", "Bogus-v0"]),
    ("a2c_cartpole", ["--num-envs", "0"]),
    ("a2c_cartpole", ["--gamma", "1.5"]),
    ("a2c_cartpole", ["--hidden", "0"]),
    ("a2c_cartpole", ["--episodes", "0"]),
    ("a2c_cartpole", ["--device", "tpu"]),
    ("a2c_cartpole", ["--frames", "ten"]),
    ("a2c_cartpole", ["--bogus-flag"]),
    ("a2c_cartpole", ["--loc-bound", "-1"]),
    ("a2c_cartpole", ["--log-every", "0"]),
    ("a2c_cartpole", ["--env-id", "Pendulum-v1", "--reward-scale", "0"]),
    ("a2c_cartpole", ["--env-id=Pendulum-v1", "--shared"]),
    # the maze
    ("qmaze_tabular", ["--sizes", "3"]),
    ("qmaze_tabular", ["--sizes", "10001"]),
    ("qmaze_tabular", ["--planning", "-1"]),
    ("qmaze_tabular", ["--rule", "td_lambda"]),
    ("qmaze_tabular", ["--init", "nan"]),
    ("qmaze_tabular", ["--bonus", "-1"]),
    ("qmaze_tabular", ["--alpha", "0"]),
    ("qmaze_tabular", ["--gamma", "1"]),
    ("qmaze_tabular", ["--slip", "2"]),
    ("qmaze_tabular", ["--env-id", "CartPole-v1"]),
    ("qmaze_tabular", ["--maze-seed", "-1"]),
    ("qmaze_tabular", ["--preset", "fast"]),
    ("qmaze_tabular", ["--eps-decay", "0"]),
    # the lecture's experiments
    ("rl_basics", ["--episodes", "0"]),
    ("rl_basics", ["--env-id", "CartPole-v7"]),
    ("returns_discounting", ["--gammas", "0.5", "1.5"]),
    ("returns_discounting", ["--episodes", "0"]),
    ("policy_comparison", ["--episodes", "1"]),
    ("policy_comparison", ["--alpha", "1.5"]),
    ("policy_comparison", ["--reference", "nope"]),
    ("policy_comparison", ["--eval-seed", "-1"]),
    ("epsilon_decay", ["--base", "bogus"]),
    ("epsilon_decay", ["--eval-seed", "-5"]),
    ("epsilon_decay", ["--exp-decay", "1.5"]),
    ("sample_size", ["--a", "nope"]),
    ("sample_size", ["--power", "1.5"]),
    ("tune_heuristic", ["--env-id", "Acrobot-v1"]),
    ("tune_heuristic", ["--env-id", "Bogus-v0"]),
    ("tune_heuristic", ["--elite", "0"]),
    ("cross_eval", ["--frames", "0"]),
    ("cross_eval", ["--seeds", "0"]),
    ("check_setup", ["--env-id", "Bogus-v0"]),
    ("rl_basics", ["--device", "cuda:7"]),
    ("rl_basics", ["--seed", "-3"]),
    ("a2c_cartpole", ["--resume", "/nonexistent/run"]),
    ("a2c_sweep", ["--resume", "/nonexistent/sweep"]),
    ("a2c_sweep", ["--grid", '{"lr": [5.0]}']),
    ("a2c_sweep", ["--grid", '{"depth": [2]}']),
    ("qmaze_tabular", ["--sizes"]),
    ("qmaze_tabular", ["--episodes", "x"]),
    ("a2c_sweep", ["--grid", "{lr"]),
    ("a2c_sweep", ["--seeds", "0"]),
    ("reinforce_linear", ["--baseline", "maybe"]),
    ("reinforce_linear", ["--lr", "0"]),
    ("reinforce_linear", ["--seeds", "0"]),
    ("reinforce_linear", ["--env-id", "Pendulum-v1"]),
    ("reinforce_linear", ["--gamma", "nan"]),
    ("reinforce_linear", ["--critic-hidden", "0"]),
    ("reinforce_linear", ["--batch-episodes", "0"]),
    ("a2c_cartpole", ["--env-id", "Pendulum-v1", "--shared"]),
    ("a2c_cartpole", ["--reward-scale", "0"]),
    ("compare_algorithms", ["--algorithms", "a2c", "a2c", "reinforce"]),
    ("reinforce_linear", ["--env-id", "FrozenLake-v1"]),
    ("a2c_cartpole", ["--env-id", "Taxi-v3"]),
    ("compare_algorithms", ["--algorithms", "a2c", "ppo"]),
    ("compare_algorithms", ["--algorithms", "a2c"]),
    ("compare_algorithms", ["--seeds", "1"]),
    ("compare_algorithms", ["--env-id", "MountainCar-v0"]),
    ("compare_algorithms", ["--frames", "100", "--eval-every", "1000"]),
]


@pytest.mark.parametrize("name,argv", CASES, ids=[f"{n} {' '.join(a)}" for n, a in CASES])
def test_bad_command_line_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, name, argv):
    config, main = recipe(name)
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as exc:
        run_cli(config, main, [*argv, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert not out.exists()


def _api_cases():
    import torch

    from pipeline.analysis import stats
    from pipeline.analysis.evaluation import plays_summary
    from pipeline.envs.maze import QMazeEnv
    from pipeline.envs.maze_layout import prim_maze
    from pipeline.modules.exploration import epsilon_at
    from pipeline.tabular.mdp import FiniteMDP

    return [
        ("holm with p > 1", lambda: stats.adjust([1.5, -0.2], "holm"), "p-values must be in"),
        ("unknown correction", lambda: stats.adjust([0.1], "fdr"), "method must be"),
        ("summary of inf", lambda: stats.summarize([float("inf"), 1.0]), "non-finite"),
        ("compare with NaN", lambda: stats.compare([1.0, float("nan")], [1.0, 2.0]), "non-finite"),
        ("power at alpha 1.5", lambda: stats.power_of(10, 0.5, alpha=1.5), "alpha must be"),
        ("episodes at power 2", lambda: stats.episodes_needed(0.5, power=2.0), "power must be"),
        ("plays of NaN", lambda: plays_summary(torch.tensor([float("nan"), 1.0]), 500), "finite"),
        ("unknown schedule", lambda: epsilon_at(3, "cosine", 1.0, 0.0, 0.9), "schedule must be"),
        ("negative batch", lambda: QMazeEnv(prim_maze(7, seed=0), batch_size=-1), "batch_size"),
        ("maze size 4", lambda: prim_maze(4, seed=0), "size"),
        ("not toy-text", lambda: FiniteMDP.from_gym("CartPole-v1"), "transition table"),
    ]


@pytest.mark.parametrize("index", range(11))
def test_bad_api_call_raises_value_error_naming_the_rule(index):
    name, call, words = _api_cases()[index]
    with pytest.raises(ValueError, match=words):
        call()


@pytest.mark.parametrize("broken", ["checkpoint", "config"])
def test_resume_of_a_corrupt_run_is_refused_and_leaves_it_as_it_was(tmp_path, capsys, broken):
    import json

    a2c_config, a2c_main = recipe("a2c_cartpole")
    run = tmp_path / "run"
    run.mkdir()
    config = {"config": {"env_id": "CartPole-v1", "frames": 6000, "hidden": [16]}}
    (run / "config.json").write_text("{not json" if broken == "config" else json.dumps(config))
    (run / "checkpoint.pt").write_bytes(b"PK\x03\x04 half a zip")
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    with pytest.raises(SystemExit) as exc:
        run_cli(a2c_config, a2c_main, ["--resume", str(run)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and str(run) in err[0]
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_an_unwritable_out_is_one_line(tmp_path, capsys):
    config, main = recipe("rl_basics")
    with pytest.raises(SystemExit) as exc:
        run_cli(config, main, ["--episodes", "2", "--out", "/proc/pipeline-test/x"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "/proc/pipeline-test/x" in err[0]


def test_a_directory_that_is_not_a_sweep_is_one_line_for_the_cross_test(tmp_path, capsys):
    config, main = recipe("cross_eval")
    (tmp_path / "v0").mkdir()
    with pytest.raises(SystemExit) as exc:
        run_cli(
            config,
            main,
            ["--v0-sweep", str(tmp_path / "v0"), "--v1-sweep", str(tmp_path / "v0"), "--out", str(tmp_path / "x")],
        )
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "is not a finished a2c_sweep directory" in err[0]
    assert not (tmp_path / "x").exists()
