import pytest

from tests.conftest import read_json, run_recipe
from tests.learning_cases import CASES

KEYS = (
    "size",
    "episodes",
    "train_seconds",
    "avg_steps_per_episode",
    "avg_reward_per_episode",
    "greedy_success_rate",
    "greedy_value",
    "optimal_value",
    "random_value",
    "normalised_gap",
    "greedy_expected_steps",
    "optimal_expected_steps",
    "learner",
    "learner_options",
    "compile_seconds",
)


def test_qmaze_default_learner_solves_small_mazes(tmp_path):
    case = CASES["maze_solves_size_9"]
    out = tmp_path / "q"
    proc = run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    s = read_json(out / "summary.json")
    assert case.holds(case.figure(s))
    assert [r["size"] for r in s["runs"]] == [9]
    # the judge leads: success within the cap and the steps against the fewest, then the value gap at gamma 1
    assert list(s)[0] == "judge" and s["config"]["gamma"] == 1.0
    judge = s["judge"][0]
    assert list(judge)[:3] == ["task", "success", "steps_ratio"] and judge["objective"].startswith("shortest path")
    assert judge["steps_ratio"] == pytest.approx(s["runs"][0]["greedy_expected_steps"] / judge["fewest_steps"])
    header = next(line for line in proc.stdout.splitlines() if line.strip().startswith("task"))
    assert header.split()[:3] == ["task", "success", "steps"]
    for r in s["runs"]:
        # whether the engine compiled is the auto rule's call on this machine's timings (tests/tabular/test_engine.py
        # checks the rule itself): the numbers are the same either way
        assert r["engine"] in ("fused", "fused (eager)") and r["learner"].startswith("Dyna-Q (n=8, backward replay)")
        assert r["learner_options"]["replay"] and r["learner_options"]["optimism"] == "manhattan"
        for key in KEYS:
            assert key in r, key
        assert r["episodes"] == 200
        assert r["random_value"] < r["greedy_value"] <= r["optimal_value"] + 1e-6
        assert r["greedy_success_rate"] > 0.99 and r["greedy_expected_steps"] <= 1.1 * r["optimal_expected_steps"]
    layout = (out / "size9" / "layout.txt").read_text().splitlines()
    assert len(layout) == 9 and all(len(line) == 9 for line in layout) and set("".join(layout)) <= set("#.OT")
    for name in ("q_table.pt", "maze.txt", "learned_policy.png", "optimal_policy.png", "greedy_path.png"):
        assert (out / "size9" / name).exists()
    assert "I" in (out / "size9" / "maze.txt").read_text()
    from pipeline.run.logger import read_events

    scalars = read_events(out)["scalars"]
    assert len(scalars["train/size9/episode_return"]) == 200 and "train/size9/epsilon" in scalars
    assert "loss/size9/td_error" in scalars and "eval/size9/greedy_success_rate" in scalars


@pytest.mark.parametrize(
    "name,engine",
    [
        ("collector_dyna", "collector"),
        ("eager_dyna", "fused (eager)"),
        ("collector_double_q", "collector"),
        ("collector_sarsa", "collector"),
    ],
)
def test_maze_through_the_collector_chain_and_eager_engine(tmp_path, name, engine):
    case = CASES[f"maze_{name}"]
    out = tmp_path / "run"
    run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    s = read_json(out / "summary.json")
    r = s["runs"][0]
    episodes = int(case.argv[case.argv.index("--episodes") + 1])
    assert r["engine"] == engine and r["episodes"] == episodes and r["learner_options"]["bonus"] == 0.5
    assert case.holds(case.figure(s)), (r["greedy_success_rate"], r["normalised_gap"])


def test_coursework_preset_explains_its_gamma(tmp_path):
    out = tmp_path / "cw"
    proc = run_recipe(
        "qmaze_tabular",
        "--preset",
        "coursework",
        "--sizes",
        "30",
        "--episodes",
        "15",  # what it explains is the exact optimum's, not the training's: one episode per env
        "--num-envs",
        "15",
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    assert s["config"]["gamma"] == 0.9 and s["config"]["alpha"] == 0.1 and s["config"]["planning"] == 0
    r = s["runs"][0]
    assert r["learner"].startswith("Q-learning") and r["learner_options"]["init"] == 0.0
    # at gamma 0.9 V*'s own greedy policy does not take the fewest-steps path at size 30
    assert (r["vstar_greedy_expected_steps"] or float("inf")) > 10 * r["optimal_expected_steps"]
    assert "barely points at the exit" in proc.stdout and "0.9^" in proc.stdout


def test_frozenlake_reaches_its_optimum(tmp_path):
    case = CASES["frozenlake_optimum"]
    out = tmp_path / "fl"
    run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    r = read_json(out / "summary.json")["runs"][0]
    assert case.holds(case.figure(read_json(out / "summary.json")))
    assert r["engine"] in ("fused", "fused (eager)")  # the auto rule's call on this machine's timings
    assert read_json(out / "summary.json")["config"]["gamma"] == 0.99  # its steps are free: no gamma 1
    assert r["optimal_value"] == pytest.approx(0.5420, abs=1e-3)
    assert r["learner"].startswith("Dyna-Q (n=8), initial value 1")


def test_bad_input_message_is_one_line(tmp_path):
    proc = run_recipe("qmaze_tabular", "--planning", "-1", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == ["error: --planning must be >= 0, got -1"]
    assert not (tmp_path / "x").exists()


def test_a_run_over_sizes_resumes_at_the_size_it_had_reached(tmp_path):
    import json

    from pipeline.algos import tabular_td
    from tests.conftest import load_recipe

    train = load_recipe("qmaze_tabular")[1]
    args = dict(sizes=(7, 9), episodes=40, num_envs=5, compile="off", fused_steps=64, progress=False)
    whole = train(tabular_td.config_for(**args, out=tmp_path / "whole"))
    cut = tmp_path / "cut"
    train(tabular_td.config_for(**{**args, "sizes": (7,)}, out=cut))
    # as if killed after the first size: the stored config asks for both sizes
    stored = json.loads((cut / "config.json").read_text())
    stored["config"]["sizes"] = [7, 9]
    (cut / "config.json").write_text(json.dumps(stored))
    (cut / "summary.json").unlink()
    first = (cut / "runs_done.json").read_text()
    resumed = train(tabular_td.Config(resume=cut))
    assert [r["size"] for r in resumed["runs"]] == [7, 9]
    assert json.loads(first)[0] == resumed["runs"][0]  # the finished size is kept as it was
    keys = ("greedy_value", "normalised_gap", "greedy_success_rate", "avg_steps_per_episode")
    for a, b in zip(whole["runs"], resumed["runs"], strict=True):
        assert all(a[k] == b[k] for k in keys)


def test_a_run_stopped_inside_a_size_resumes_to_one_gos_numbers_and_events(tmp_path, monkeypatch):
    from pipeline.algos import tabular_td
    from pipeline.run.logger import read_events
    from tests.conftest import load_recipe

    train = load_recipe("qmaze_tabular")[1]
    args = dict(sizes=(7, 9), episodes=40, num_envs=5, compile="off", fused_steps=64, progress=False)
    whole = train(tabular_td.config_for(**args, out=tmp_path / "whole"))
    add = tabular_td.EpisodeLog.add

    def stopped(self, returns, lengths):
        add(self, returns, lengths)
        if self.tag == "size9" and len(self.returns) >= 15:  # inside the second size, some episodes logged
            raise KeyboardInterrupt

    monkeypatch.setattr(tabular_td.EpisodeLog, "add", stopped)
    with pytest.raises(KeyboardInterrupt):
        train(tabular_td.config_for(**args, out=tmp_path / "cut"))
    monkeypatch.setattr(tabular_td.EpisodeLog, "add", add)
    assert not (tmp_path / "cut" / "summary.json").exists()
    resumed = train(tabular_td.Config(resume=tmp_path / "cut"))
    timings = {"train_seconds", "compile_seconds", "steps_per_second", "seconds", "run_dir", "engine"}
    untimed = [[{k: v for k, v in r.items() if k not in timings} for r in s["runs"]] for s in (whole, resumed)]
    assert untimed[0] == untimed[1]
    scalars = [read_events(tmp_path / name)["scalars"] for name in ("whole", "cut")]
    assert scalars[0].keys() == scalars[1].keys()
    for tag, events in scalars[0].items():
        assert sorted(scalars[1][tag]) == sorted(events), tag  # each step once, with one go's value
