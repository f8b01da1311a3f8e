"""Bad command lines, every recipe: exit status 2, one line on stderr, nothing written.

In-process through each recipe's command-line entry point (``run_cli(Config, main, argv)``), so the
matrix costs no subprocess imports. The recipe scripts are loaded by path (they are scripts, not modules).
"""

import pytest

from pipeline.run.cli import run_cli
from tests.conftest import load_recipe as recipe

CASES = [
    ("a2c_cartpole", ["--lr", "3"], "--lr must be in (0, 1)"),
    ("a2c_cartpole", ["--lr", "nan"], "--lr must be in (0, 1)"),
    ("a2c_cartpole", ["--lr-horizon", "-1"], "--lr-horizon must be >= 0 frames, got -1"),
    ("a2c_cartpole", ["--optimizer", "sgd"], "--optimizer must be one of ('adam', 'rmsprop')"),
    ("a2c_cartpole", ["--max-grad-norm", "nan"], "--max-grad-norm and --optim-eps must be finite and > 0"),
    ("a2c_cartpole", ["--entropy-coef", "nan"], "--entropy-coef and --critic-coef must be finite and >= 0"),
    ("a2c_cartpole", ["--optim-eps", "nan"], "--max-grad-norm and --optim-eps must be finite and > 0"),
    ("a2c_cartpole", ["--critic-coef", "-1"], "--entropy-coef and --critic-coef must be finite and >= 0"),
    ("a2c_cartpole", ["--seed", "99999999999999999999999"], "seed must be an integer in [0, 2**63)"),
    ("a2c_cartpole", ["--seed", "-1"], "seed must be an integer in [0, 2**63)"),
    ("a2c_cartpole", ["--backend", "bogus"], "--backend must be one of ('auto', 'torch', 'gym')"),
    (
        "a2c_cartpole",
        ["--backend", "torch", "--env-id", "Acrobot-v1"],
        "--backend torch runs CartPole-v0, CartPole-v1, Pendulum-v1 only",
    ),
    ("a2c_cartpole", ["--env-id", "Bogus-v0"], "unknown env id 'Bogus-v0'"),
    ("a2c_cartpole", ["--num-envs", "0"], "--num-envs must be >= 1"),
    ("a2c_cartpole", ["--gamma", "1.5"], "--gamma and --gae-lambda must be in [0, 1]"),
    ("a2c_cartpole", ["--hidden", "0"], "--hidden must be positive widths"),
    ("a2c_cartpole", ["--episodes", "0"], "--episodes must be >= 1"),
    ("a2c_cartpole", ["--device", "tpu"], "device must be auto, cpu, cuda, cuda:N or mps"),
    ("a2c_cartpole", ["--frames", "ten"], "--frames: invalid literal for int() with base 10: 'ten'"),
    ("a2c_cartpole", ["--bogus-flag"], "unrecognized arguments: --bogus-flag (see --help)"),
    ("a2c_cartpole", ["--loc-bound", "-1"], "--loc-bound must be in (0, 20] or None (unbounded)"),
    ("a2c_cartpole", ["--log-every", "0"], "--log-every must be >= 1"),
    ("a2c_cartpole", ["--env-id", "Pendulum-v1", "--reward-scale", "0"], "--reward-scale must be finite and > 0"),
    (
        "a2c_cartpole",
        ["--env-id=Pendulum-v1", "--shared"],
        "--shared is for discrete actions; 'Pendulum-v1' has continuous ones",
    ),
    ("qmaze_tabular", ["--sizes", "3"], "--sizes must be in [5, "),
    ("qmaze_tabular", ["--sizes", "10001"], "--sizes must be in [5, "),
    ("qmaze_tabular", ["--planning", "-1"], "--planning must be >= 0"),
    ("qmaze_tabular", ["--rule", "td_lambda"], "--rule must be one of ('q_learning', 'sarsa', 'double_q')"),
    ("qmaze_tabular", ["--init", "nan"], "--init must be in [-1000000000000.0, 1000000000000.0]"),
    ("qmaze_tabular", ["--bonus", "-1"], "--bonus must be in [0, 1000000000000.0]"),
    ("qmaze_tabular", ["--alpha", "0"], "--alpha must be in (0, 1]"),
    ("qmaze_tabular", ["--gamma", "1.5"], "--gamma must be in [0, 1"),
    ("qmaze_tabular", ["--move-prob", "2"], "--move-prob must be in [0, 1]"),
    ("qmaze_tabular", ["--env-id", "CartPole-v1"], "--env-id must be a toy-text env with a transition table"),
    ("qmaze_tabular", ["--maze-seed", "-1"], "--maze-seed must be in [0, 2**63)"),
    ("qmaze_tabular", ["--preset", "fast"], "--preset must be one of ('solve', 'coursework', 'fig2.2')"),
    ("qmaze_tabular", ["--eps-decay", "0"], "--eps-decay must be in (0, 1]"),
    ("rl_basics", ["--episodes", "0"], "--episodes must be >= 1"),
    ("rl_basics", ["--env-id", "CartPole-v7"], "unknown env id 'CartPole-v7'; close matches: CartPole-v1"),
    ("returns_discounting", ["--gammas", "0.5", "1.5"], "--gammas must be a non-empty list of values in [0, 1]"),
    ("returns_discounting", ["--episodes", "0"], "--episodes must be >= 1"),
    ("policy_comparison", ["--episodes", "1"], "--episodes must be >= 2 for the tests"),
    ("policy_comparison", ["--alpha", "1.5"], "--alpha and --power must be in (0, 1)"),
    ("policy_comparison", ["--reference", "nope"], "--reference must be one of ['angle', 'angle_velocity',"),
    ("policy_comparison", ["--eval-seed", "-1"], "--eval-seed must be in [0, 2**31)"),
    (
        "epsilon_decay",
        ["--base", "bogus"],
        "--base must be one of ('angle', 'angle_velocity', 'full_state', 'cart_velocity', 'tuned')",
    ),
    ("epsilon_decay", ["--eval-seed", "-5"], "--eval-seed must be in [0, 2**31)"),
    ("epsilon_decay", ["--exp-decay", "1.5"], "need 0 <= --eps-end <= --eps-init <= 1 and 0 < --exp-decay <= 1"),
    ("sample_size", ["--a", "nope"], "unknown policy 'nope'; choose from ['angle',"),
    ("sample_size", ["--power", "1.5"], "need --pilot >= 2 and --alpha, --power in (0, 1)"),
    (
        "tune_heuristic",
        ["--env-id", "Acrobot-v1"],
        "--env-id must be CartPole-v0 or CartPole-v1 (the heuristic is CartPole's)",
    ),
    ("tune_heuristic", ["--env-id", "Bogus-v0"], "unknown env id 'Bogus-v0'"),
    ("tune_heuristic", ["--elite", "0"], "--elite must be in [1, --population=24]"),
    ("cross_eval", ["--frames", "0"], "--seeds and --frames must be >= 1, --plays >= 2 and --early-stop >= 0"),
    ("cross_eval", ["--seeds", "0"], "--seeds and --frames must be >= 1, --plays >= 2 and --early-stop >= 0"),
    ("check_setup", ["--env-id", "Bogus-v0"], "unknown env id 'Bogus-v0'"),
    ("rl_basics", ["--device", "cuda:7"], "device 'cuda:7' requested but CUDA is not available"),
    ("rl_basics", ["--seed", "-3"], "seed must be an integer in [0, 2**63)"),
    ("a2c_cartpole", ["--resume", "/nonexistent/run"], "--resume '/nonexistent/run' has no config.json"),
    (
        "a2c_sweep",
        ["--resume", "/nonexistent/sweep"],
        "--resume '/nonexistent/sweep' is not a sweep directory (no config.json)",
    ),
    (
        "a2c_sweep",
        ["--grid", '{"lr": [5.0]}'],
        "--grid trial {'num_envs': 6, 'lr': 5.0, 'hidden': 32, 'episodes': 1000, 'seed': 0}: --lr must be in (0, 1)",
    ),
    ("a2c_sweep", ["--grid", '{"depth": [2]}'], "--grid keys must be among ('num_envs', 'lr', 'hidden', 'episodes')"),
    ("qmaze_tabular", ["--sizes"], "--sizes needs at least one size"),
    ("qmaze_tabular", ["--episodes", "x"], "--episodes: invalid literal for int() with base 10: 'x'"),
    ("a2c_sweep", ["--grid", "{lr"], "--grid is not valid JSON"),
    ("a2c_sweep", ["--seeds", "0"], "--seeds, --test-episodes and --cpus must be >= 1"),
    ("reinforce_linear", ["--baseline", "maybe"], "--baseline must be one of ('without', 'with', 'both')"),
    ("reinforce_linear", ["--lr", "0"], "--lr must be in (0, 1)"),
    ("reinforce_linear", ["--seeds", "0"], "--seeds must be >= 1"),
    (
        "reinforce_linear",
        ["--env-id", "Pendulum-v1"],
        "reinforce_linear's softmax policy needs a discrete action space; 'Pendulum-v1' has continuous actions",
    ),
    ("reinforce_linear", ["--gamma", "nan"], "--gamma must be in [0, 1]"),
    ("reinforce_linear", ["--critic-hidden", "0"], "--critic-hidden must be positive widths"),
    ("reinforce_linear", ["--batch-episodes", "0"], "--batch-episodes must be >= 1"),
    (
        "a2c_cartpole",
        ["--env-id", "Pendulum-v1", "--shared"],
        "--shared is for discrete actions; 'Pendulum-v1' has continuous ones",
    ),
    ("a2c_cartpole", ["--reward-scale", "0"], "--reward-scale must be finite and > 0"),
    (
        "compare_algorithms",
        ["--algorithms", "a2c", "a2c", "reinforce"],
        "--algorithms must be at least two different ones of",
    ),
    (
        "reinforce_linear",
        ["--env-id", "FrozenLake-v1"],
        "softmax policy needs a vector (1-D Box) observation; 'FrozenLake-v1' has another kind (toy-text envs",
    ),
    ("compare_algorithms", ["--algorithms", "a2c", "ppo"], "--algorithms must be at least two different ones of"),
    ("compare_algorithms", ["--algorithms", "a2c"], "--algorithms must be at least two different ones of"),
    ("compare_algorithms", ["--seeds", "1"], "--seeds must be >= 2 and --frames >= --eval-every >= 1"),
    (
        "compare_algorithms",
        ["--env-id", "MountainCar-v0"],
        "--env-id must be one of ('CartPole-v1', 'CartPole-v0', 'Acrobot-v1')",
    ),
    (
        "compare_algorithms",
        ["--frames", "100", "--eval-every", "1000"],
        "--seeds must be >= 2 and --frames >= --eval-every >= 1",
    ),
    (
        "a2c_cartpole",
        ["--env-id", "Taxi-v4"],
        "A2C's networks needs a vector (1-D Box) observation; 'Taxi-v4' has another kind (toy-text envs",
    ),
    (
        "a2c_cartpole",
        ["--env-id", "FrozenLake-v1"],
        "A2C's networks needs a vector (1-D Box) observation; 'FrozenLake-v1' has another kind (toy-text envs",
    ),
]


@pytest.mark.parametrize("name,argv,phrase", CASES, ids=[f"{n} {' '.join(a)}" for n, a, _ in CASES])
def test_bad_command_line_exits_2_with_one_line_naming_the_flag_and_rule(tmp_path, capsys, name, argv, phrase):
    config, main = recipe(name)
    out = tmp_path / "run"
    with pytest.raises(SystemExit, match="^2$") as exc:
        run_cli(config, main, [*argv, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert phrase in err[0], err[0]
    assert not out.exists()


def _api_cases():
    import torch

    from pipeline.analysis import stats
    from pipeline.analysis.evaluation import plays_summary
    from pipeline.envs.maze import QMazeEnv
    from pipeline.envs.maze.layout import prim_maze
    from pipeline.modules.exploration import epsilon_at
    from pipeline.tabular.mdp import FiniteMDP

    return [
        ("holm with p > 1", lambda: stats.adjust([1.5, -0.2], "holm"), r"p-values must be in \[0, 1\]"),
        ("unknown correction", lambda: stats.adjust([0.1], "fdr"), "method must be 'bonferroni' or 'holm'"),
        ("summary of inf", lambda: stats.summarize([float("inf"), 1.0]), "1 non-finite value.* returns must be finite"),
        ("compare with NaN", lambda: stats.compare([1.0, float("nan")], [1.0, 2.0]), "a holds 1 non-finite value"),
        ("power at alpha 1.5", lambda: stats.power_of(10, 0.5, alpha=1.5), r"alpha must be in \(0, 1\)"),
        ("episodes at power 2", lambda: stats.episodes_needed(0.5, power=2.0), r"power must be in \(0, 1\)"),
        ("plays of NaN", lambda: plays_summary(torch.tensor([float("nan"), 1.0]), 500), "returns must be .*finite"),
        ("unknown schedule", lambda: epsilon_at(3, "cosine", 1.0, 0.0, 0.9), "schedule must be 'constant'"),
        ("negative batch", lambda: QMazeEnv(prim_maze(7, seed=0), batch_size=-1), "batch_size must be an integer >= 0"),
        ("maze size 4", lambda: prim_maze(4, seed=0), "size must be >= 5"),
        ("not toy-text", lambda: FiniteMDP.from_gym("CartPole-v1"), "'CartPole-v1' has no transition table"),
    ]


API_CASES = _api_cases()


@pytest.mark.parametrize("name,call,words", API_CASES, ids=[c[0] for c in API_CASES])
def test_bad_api_call_raises_value_error_naming_the_rule(name, call, words):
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
    with pytest.raises(SystemExit, match="^2$") as exc:
        run_cli(a2c_config, a2c_main, ["--resume", str(run)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and str(run) in err[0]
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_an_unwritable_out_is_one_line(tmp_path, capsys):
    config, main = recipe("rl_basics")
    with pytest.raises(SystemExit, match="^2$") as exc:
        run_cli(config, main, ["--episodes", "2", "--out", "/proc/pipeline-test/x"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "/proc/pipeline-test/x" in err[0]


def test_a_directory_that_is_not_a_sweep_is_one_line_for_the_cross_test(tmp_path, capsys):
    config, main = recipe("cross_eval")
    (tmp_path / "v0").mkdir()
    with pytest.raises(SystemExit, match="^2$") as exc:
        run_cli(
            config,
            main,
            ["--v0-sweep", str(tmp_path / "v0"), "--v1-sweep", str(tmp_path / "v0"), "--out", str(tmp_path / "x")],
        )
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "is not a finished a2c_sweep directory" in err[0]
    assert not (tmp_path / "x").exists()
