"""The maze's coursework presets: Fig 2.1 (coursework) and Fig 2.2 (fig2.2), their per-size budgets, the report's
columns printed beside ours and the exact figures of what the exploration costs."""

import pytest
import torch

from pipeline.algos import tabular_td
from pipeline.envs.maze.layout import WALL, manhattan_to_exit
from pipeline.run.errors import ConfigError
from pipeline.tabular.scoring import solve_optimum
from tests.conftest import read_json, run_recipe


def test_each_preset_resolves_to_its_setting():
    solve = tabular_td.config_for()
    assert (solve.sizes, solve.episodes_per_size, solve.gamma, solve.alpha, solve.planning, solve.eps_init) == (
        (40,),
        (800,),  # max(500, 20 x size)
        1.0,
        0.1,
        8,
        0.5,
    )
    sized = tabular_td.config_for("solve", sizes=(9, 100))
    assert (
        sized.episodes_per_size == (500, 2000) and tabular_td.config_for("solve", episodes=70).episodes_per_size is None
    )
    toy = tabular_td.config_for("solve", env_id="FrozenLake-v1")
    assert (toy.episodes, toy.episodes_per_size, toy.eps_init) == (2000, None, 1.0)
    cw = tabular_td.config_for("coursework")
    assert cw.eps_init == 1.0 and tabular_td.config_for("fig2.2").eps_init == 1.0
    assert (cw.sizes, cw.episodes, cw.episodes_per_size, cw.gamma, cw.alpha, cw.planning, cw.eps_decay) == (
        (15, 20, 30, 40),
        2000,
        None,
        0.9,
        0.1,
        0,
        0.999,
    )
    f22 = tabular_td.config_for("fig2.2")
    assert (f22.sizes, f22.episodes_per_size, f22.gamma, f22.alpha, f22.planning, f22.eps_decay) == (
        (15, 20, 30, 40),
        (2000, 2000, 500, 500),
        0.8,
        0.01,
        0,
        0.999,
    )
    assert [tabular_td.at_size(f22, s).episodes for s in f22.sizes] == [2000, 2000, 500, 500]
    tabular_td.validate(f22)
    # a size's budget from the preset where --episodes is not given; a flag wins over the preset
    assert tabular_td.config_for("fig2.2", sizes=(30,)).episodes_per_size == (500,)
    assert tabular_td.config_for("fig2.2", sizes=(15, 7)).episodes_per_size == (2000, 500)
    flat = tabular_td.config_for("fig2.2", episodes=20)
    assert flat.episodes_per_size is None and tabular_td.at_size(flat, 30).episodes == 20
    own = tabular_td.config_for("fig2.2", sizes=(7, 9), episodes_per_size=(10, 20))
    assert [tabular_td.at_size(own, s).episodes for s in (7, 9)] == [10, 20]
    for bad, rule in (
        (dict(sizes=(7, 9), episodes_per_size=(10,)), "^episodes_per_size needs one budget per maze size"),
        (dict(sizes=(7,), episodes_per_size=(0,)), "^episodes_per_size must be >= 1, got 0"),
        (dict(sizes=(7,), episodes_per_size=(10,), num_envs=11), "^num_envs must be at most the least of"),
    ):
        with pytest.raises(ConfigError, match=rule):
            tabular_td.validate(tabular_td.config_for("fig2.2", **bad))
    with pytest.raises(ConfigError, match="^preset must be one of"):
        tabular_td.config_for("fast")


def test_the_solve_preset_starts_at_the_manhattan_bound_which_is_above_every_optimal_value():
    cfg = tabular_td.config_for(sizes=(15,))
    assert cfg.optimism == "manhattan" and tabular_td.config_for("solve", env_id="FrozenLake-v1").optimism == "flat"
    task = tabular_td.make_task(cfg, 15)
    table, top = tabular_td.initial_table(cfg, task), tabular_td.initial_value(cfg, task)
    d = manhattan_to_exit(task.layout).double()
    assert torch.equal(table, (top - (d - 1).clamp(min=0)).float()[:, None].expand(225, 4))
    # admissible: no optimal value is above it, and with moves that never slip it is V* itself next to the exit (a
    # bound one step lower would cut V* there, one step higher would leave a gap)
    free = task.layout.flatten() != WALL
    for move_prob in (0.6, 1.0):
        mdp = tabular_td.make_task(tabular_td.config_for(sizes=(15,), move_prob=move_prob), 15).mdp
        gap = table[free, 0].double() - solve_optimum(mdp, 1.0).V_star[free]
        assert float(gap.min()) >= -1e-9 and (move_prob < 1 or float(gap.min()) == pytest.approx(0.0, abs=1e-9))
    flat = tabular_td.initial_table(tabular_td.config_for(sizes=(15,), optimism="flat"), task)
    assert bool((flat == top).all()) and tabular_td.learner_of(cfg, top)["learner"].endswith(
        "initial values 225 - (Manhattan distance to the exit - 1)"
    )
    with pytest.raises(ConfigError, match="^optimism must be flat or manhattan .* with env_id 'FrozenLake-v1'"):
        tabular_td.validate(tabular_td.config_for("solve", env_id="FrozenLake-v1", optimism="manhattan"))


def test_bad_preset_is_refused_with_one_line(tmp_path):
    proc = run_recipe("qmaze_tabular", "--preset", "x", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: --preset must be one of ('solve', 'coursework', 'fig2.2'), got 'x'"
    ]
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "preset,figure,theirs",
    [("fig2.2", "Fig 2.2", ("57.7", "42.4", "37.1")), ("coursework", "Fig 2.1", ("28.5", "132.5", "16.7"))],
)
def test_coursework_presets_print_the_reports_columns_beside_ours(tmp_path, preset, figure, theirs):
    from pipeline.run.logger import read_events

    out = tmp_path / "run"
    # a tiny run: size 15 (a row of the report's table) and size 7 (none), 10 and 20 episodes, capped at size^2
    proc = run_recipe(
        "qmaze_tabular",
        "--preset",
        preset,
        "--sizes",
        "15",
        "7",
        "--episodes-per-size",
        "10",
        "20",
        "--num-envs",
        "5",
        "--max-steps-factor",
        "1",
        "--compile",
        "off",
        "--no-progress",
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    r15, r7 = s["runs"]
    assert (r15["episodes"], r7["episodes"]) == (10, 20) and (r15["episode_cap"], r7["episode_cap"]) == (225, 49)
    lengths = read_events(out)["scalars"]["train/size15/episode_length"]
    assert r15["capped_episodes"] == sum(v >= 225 for _, v in lengths)
    rows = {tuple(line.split()[:3]): line for line in proc.stdout.splitlines()}
    row15 = rows["15", "10", "|"]
    cells = row15.split()
    assert cells[3:5] == [theirs[0], f"{r15['avg_steps_per_episode']:,.1f}"]
    assert cells[6:8] == [theirs[1], f"{r15['avg_reward_per_episode']:,.1f}"]
    assert cells[9] == theirs[2]
    assert f"{r15['capped_episodes']} of 10 (225)" in row15
    assert rows["7", "20", "|"].split()[3:5] == ["-", f"{r7['avg_steps_per_episode']:,.1f}"]
    assert f"the coursework report's {figure}" in proc.stdout and "hit the cap:" in proc.stdout
    x = r15["exploration"]
    assert x["final_epsilon"] == pytest.approx(0.999**10) and x["mean_epsilon"] == pytest.approx(
        sum(0.999**k for k in range(10)) / 10
    )
    assert len(s["why_steps"]) == 2 and s["why_steps"][0] in proc.stdout and "epsilon ends at 0.99" in proc.stdout
    # the stored config resumes with its per-size budgets
    assert tabular_td.resumed(out)[0].episodes_per_size == (10, 20)


def test_policy_figures_are_the_exact_episode_figures():
    """A deterministic policy through the one-action chain gives the scorer's own figures; epsilon 1 is the
    uniform random walk, whose expected steps with no cap exceed the fewest possible."""
    from pipeline.tabular.scoring import episode_statistics, score_policy, solve_optimum

    cfg = tabular_td.config_for("fig2.2", sizes=(7,))
    task = tabular_td.make_task(cfg, 7)
    opt = solve_optimum(task.mdp, cfg.gamma)
    A = task.mdp.num_actions
    fewest = tabular_td.policy_figures(task.mdp, tabular_td.epsilon_greedy(opt.fewest_policy, 0.0, A))
    assert fewest["steps"] == pytest.approx(opt.optimal_expected_steps, rel=1e-9)
    success, length = episode_statistics(task.mdp, opt.fewest_policy)
    assert (fewest["capped_success"], fewest["capped_steps"]) == pytest.approx((success, length), rel=1e-9)
    # with no cap, a deterministic policy's expected total reward is its undiscounted value
    value = score_policy(task.mdp, opt, opt.fewest_policy, tabular_td.UNDISCOUNTED)["greedy_value"]
    assert fewest["reward"] == pytest.approx(value, rel=1e-9)
    walk = tabular_td.policy_figures(task.mdp, tabular_td.epsilon_greedy(opt.fewest_policy, 1.0, A))
    uniform = tabular_td.policy_figures(task.mdp, torch.full((task.mdp.num_states, A), 0.25, dtype=torch.float64))
    assert walk == pytest.approx(uniform, rel=1e-9)
    assert walk["steps"] > 5 * opt.optimal_expected_steps and walk["reward"] < fewest["reward"]


def test_a_run_stored_without_eps_init_is_refused_as_another_versions(tmp_path):
    import json

    from pipeline.run.errors import ConfigError
    from pipeline.run.rundir import write_config

    cfg = tabular_td.config_for("solve", sizes=(9,), out=tmp_path)
    write_config(tmp_path, cfg, cfg.seed, "cpu")
    assert tabular_td.resumed(tmp_path)[0].eps_init == 0.5  # stored resolved: the solve preset's
    stored = json.loads((tmp_path / "config.json").read_text())
    del stored["config"]["eps_init"]
    (tmp_path / "config.json").write_text(json.dumps(stored))
    with pytest.raises(ConfigError, match="run of another version"):
        tabular_td.resumed(tmp_path)
