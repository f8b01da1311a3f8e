import pytest

from tests.conftest import read_json, run_recipe

KEYS = ("size", "episodes", "train_seconds", "avg_steps_per_episode", "avg_reward_per_episode",
        "greedy_success_rate", "greedy_value", "optimal_value", "random_value", "normalised_gap",
        "greedy_expected_steps", "optimal_expected_steps")


def test_qmaze_short_run(tmp_path):
    out = tmp_path / "q"
    run_recipe("qmaze_tabular", "--sizes", "9", "11", "--episodes", "400", "--num-envs", "20",
               "--eval-episodes", "50", "--out", str(out))
    s = read_json(out / "summary.json")
    assert [r["size"] for r in s["runs"]] == [9, 11]
    for r in s["runs"]:
        assert r["engine"] == "fused" and r["compile_seconds"] > 0
        for key in KEYS:
            assert key in r, key
        assert r["episodes"] == 400
        assert r["random_value"] < r["greedy_value"] <= r["optimal_value"] + 1e-6
        assert r["greedy_success_rate"] > 0.9
        assert r["optimal_expected_steps"] <= (r["greedy_expected_steps"] or float("inf")) + 1e-6
    layout = (out / "size9" / "layout.txt").read_text().splitlines()
    assert len(layout) == 9 and all(len(line) == 9 for line in layout) and set("".join(layout)) <= set("#.OT")
    for name in ("q_table.pt", "maze.txt", "learned_policy.png", "optimal_policy.png", "greedy_path.png"):
        assert (out / "size9" / name).exists()
    from pipeline.run.logger import read_events
    scalars = read_events(out)["scalars"]
    assert len(scalars["size9/return"]) == 400 and "size9/epsilon" in scalars and "size9/td_error" in scalars


def test_maze_through_the_collector_chain_and_eager_fused_engine(tmp_path):
    for engine, extra, name in (("collector", (), "collector"), ("fused", ("--no-compile",), "fused (eager)")):
        out = tmp_path / engine
        run_recipe("qmaze_tabular", "--sizes", "9", "--episodes", "300", "--num-envs", "10", "--engine", engine,
                   "--eval-episodes", "50", "--gamma", "0.99", *extra, "--out", str(out))
        r = read_json(out / "summary.json")["runs"][0]
        assert r["engine"] == name and r["episodes"] == 300
        assert r["greedy_success_rate"] == 1.0 and r["normalised_gap"] < 0.05


def test_frozenlake_through_the_same_chain(tmp_path):
    out = tmp_path / "fl"
    run_recipe("qmaze_tabular", "--env-id", "FrozenLake-v1", "--episodes", "3000", "--num-envs", "20",
               "--gamma", "0.99", "--eps-decay", "0.998", "--out", str(out))
    r = read_json(out / "summary.json")["runs"][0]
    assert r["optimal_value"] == pytest.approx(0.5420, abs=1e-3)
    assert r["greedy_value"] > r["random_value"]


def test_bad_input(tmp_path):
    proc = run_recipe("qmaze_tabular", "--sizes", "3", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and ">= 5" in proc.stderr
    proc = run_recipe("qmaze_tabular", "--num-envs", "500", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "episodes / 20" in proc.stderr
    proc = run_recipe("qmaze_tabular", "--engine", "fused", "--rule", "sarsa", "--out", str(tmp_path / "x"),
                      check=False)
    assert proc.returncode == 2 and "--engine collector" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
