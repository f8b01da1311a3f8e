"""The judge's work limit: past ``judge_steps`` steps of a policy's chain it reports exact bounds, not an hour of
iteration for a policy that loops (size 500's cap is 2.5 million steps), and the bounds hold the exact figures."""

import json

import pytest
import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import chain_iteration, episode_statistics, judge_steps, score_policy, solve_optimum
from tests.conftest import run_recipe


def test_the_bounds_hold_the_exact_figures_and_a_converged_chain_is_exact():
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(12, seed=2)), 0.6, 3000)
    opt = solve_optimum(mdp, 1.0)
    up = torch.zeros(mdp.num_states, dtype=torch.long)  # into the walls: episodes end only by slipping out
    for policy in (up, opt.fewest_policy):
        success, length = episode_statistics(mdp, policy)
        for work in (10, 300, 2999):
            s = score_policy(mdp, opt, policy, 1.0, work=work)
            b = s["bounds"]
            if b is None:  # every episode had ended: the figures are the full judge's
                assert (s["greedy_success_rate"], s["greedy_expected_steps"]) == (success, length)
                continue
            assert b["judged_steps"] == work and s["greedy_expected_steps"] == b["expected_steps"][0]
            lo, hi = b["success"]
            assert lo <= success <= hi and b["expected_steps"][0] <= length <= b["expected_steps"][1] + 1e-6
            assert hi - lo == pytest.approx(min(b["alive"], 1 - lo))
    # the looping policy is still going after 2,999 steps; the fewest-steps policy's episodes have all ended by 300
    assert score_policy(mdp, opt, up, 1.0, work=2999)["bounds"] is not None
    assert score_policy(mdp, opt, opt.fewest_policy, 1.0, work=300)["bounds"] is None
    assert chain_iteration(mdp, up, work=None)[2:] == (0.0, 3000)  # to the cap: nothing left to bound


def test_a_stop_rule_ends_the_chain_at_a_multiple_of_1024_steps_with_bounds_that_hold_the_exact_figures():
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(12, seed=2)), 0.6, 20_000)
    opt = solve_optimum(mdp, 1.0)
    up = torch.zeros(mdp.num_states, dtype=torch.long)  # episodes end only by slipping out of the walls
    success, length = episode_statistics(mdp, up)
    asked = []

    def stop(s, steps, alive, n):
        asked.append(n)
        return n >= 3072

    s = score_policy(mdp, opt, up, 1.0, stop=stop)
    b = s["bounds"]
    assert asked == [1024, 2048, 3072] and b["judged_steps"] == 3072
    assert b["success"][0] <= success <= b["success"][1] and b["expected_steps"][0] <= length <= b["expected_steps"][1]
    assert score_policy(mdp, opt, up, 1.0, stop=lambda *_: False)["bounds"] is None  # never decided: to the end


def test_the_judges_limit_is_the_cap_up_to_size_100_and_30_fewest_or_100000_steps_beyond():
    small = FiniteMDP.from_maze(MazeModel(prim_maze(12, seed=2)), 0.6, 100_000)
    assert judge_steps(small, solve_optimum(small, 1.0)) is None
    big = FiniteMDP.from_maze(MazeModel(prim_maze(12, seed=2)), 0.6, 10**7)
    assert judge_steps(big, solve_optimum(big, 1.0)) == 100_000


def test_a_policy_that_loops_is_judged_in_bounds_by_the_recipe(tmp_path):
    # moves that never slip and one episode of zero-init Q-learning: the greedy policy walks into an untried wall
    # for ever, so its episodes never end and the judge stops at its limit (100,000 of the cap's 162,000 steps)
    argv = ("--sizes", "9", "--max-steps-factor", "2000", "--move-prob", "1.0", "--episodes", "1", "--num-envs", "1")
    argv += ("--planning", "0", "--no-optimistic", "--no-progress", "--out", str(tmp_path / "r"))
    proc = run_recipe("qmaze_tabular", *argv)
    r = json.loads((tmp_path / "r" / "summary.json").read_text())["runs"][0]
    assert r["bounds"]["judged_steps"] == 100_000 and r["bounds"]["success"] == [0.0, 1.0]
    assert r["bounds"]["expected_steps"] == [100_000.0, 162_000.0] and r["greedy_expected_steps"] == 100_000.0
    assert ">=0.0%" in proc.stdout and "still going" in proc.stdout and "[100,000.0, 162,000.0]" in proc.stdout
