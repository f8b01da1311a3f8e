"""The maze's entrance variants solved a chunk at a time give the figures of solving them all at once."""

import math

import pytest
import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.dp import maze_model, policy_evaluation, value_iteration
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import score_policy, solve_optimum
from pipeline.tabular.variants import chunks, mean_reward_sa, over_variants


@pytest.fixture(scope="module")
def mdp():
    return FiniteMDP.from_maze(MazeModel(prim_maze(20, seed=5)), 0.6, 4000)


def test_chunks_cover_every_entrance_variant_once(mdp):
    model = mdp.dp_model
    whole = maze_model(model.env_model, 0.6)  # every variant at once, as before chunking
    parts = list(chunks(model, elements=3 * mdp.num_states))  # 3 variants a chunk
    assert [p.reward_sk.shape[0] for _, p in parts] == [3] * (model.num_variants // 3) + (
        [model.num_variants % 3] if model.num_variants % 3 else []
    )
    assert torch.equal(torch.cat([p.reward_sk for _, p in parts]), whole.reward_sk)
    assert torch.allclose(mean_reward_sa(model, elements=3 * mdp.num_states), whole._reward_sa.mean(0), atol=1e-12)


def test_policy_values_per_start_equal_the_whole_solve(mdp):
    whole = maze_model(mdp.dp_model.env_model, 0.6)
    policy = torch.randint(0, 4, (mdp.num_states,), generator=torch.Generator().manual_seed(0))
    V = policy_evaluation(whole, policy, 0.9)  # [E, S]
    at_start, mean = over_variants(
        mdp.dp_model, mdp.starts, lambda part: policy_evaluation(part, policy, 0.9), elements=mdp.num_states
    )
    assert torch.allclose(at_start, V[torch.arange(len(mdp.starts)), mdp.starts], rtol=1e-12)
    assert torch.allclose(mean, V.mean(0), rtol=1e-10)


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_the_optimum_one_variant_at_a_time_equals_all_at_once(mdp, gamma):
    """One variant a chunk against one chunk: the same policies and steps exactly; the values within value
    iteration's own tolerance (1e-8 of the largest |V|: each chunk stops when it has converged)."""
    one = solve_optimum(mdp, gamma)  # all 18 variants at once
    many = solve_optimum(mdp, gamma, elements=mdp.num_states)  # one a chunk
    assert torch.equal(one.fewest_policy, many.fewest_policy)
    assert one.vstar_greedy_expected_steps == many.vstar_greedy_expected_steps
    assert one.optimal_success == many.optimal_success
    scale = 1e-8 * max(1.0, float(mdp.reward.max()))
    assert one.optimal_value == pytest.approx(many.optimal_value, abs=10 * scale)
    assert torch.allclose(one.V_star, many.V_star, atol=10 * scale)
    a, b = (score_policy(mdp, o, o.fewest_policy, gamma) for o in (one, many))
    assert a["greedy_success_rate"] == b["greedy_success_rate"] and a["steps_ratio"] == b["steps_ratio"]
    assert math.isclose(a["greedy_value"], b["greedy_value"], rel_tol=1e-12)


def test_the_dp_functions_take_the_variants_and_give_every_variants_values(mdp):
    """``policy_evaluation`` and ``value_iteration`` on the chunked model equal them on every variant at once."""
    whole = maze_model(mdp.dp_model.env_model, 0.6)
    policy = torch.randint(0, 4, (mdp.num_states,), generator=torch.Generator().manual_seed(1))
    assert torch.allclose(policy_evaluation(mdp.dp_model, policy, 0.9), policy_evaluation(whole, policy, 0.9))
    V, Q, _ = value_iteration(mdp.dp_model, 0.9, tol=1e-12)
    V_all, Q_all, _ = value_iteration(whole, 0.9, tol=1e-12)
    assert V.shape == V_all.shape and torch.allclose(V, V_all, atol=1e-8) and torch.allclose(Q, Q_all, atol=1e-8)
