"""Planning to convergence on the learned model (``pipeline.tabular.model_solve``) against cases solved by hand."""

import pytest
import torch

from pipeline.modules.dyna import DynaModel
from pipeline.tabular.model_solve import solve_learned


def counted(n: int, transitions) -> DynaModel:
    """A chain's learned model (states 0..n-1, the goal n; action 0 "go", 1 "wait") from ``(s, a, s', times)``."""
    model = DynaModel(n + 1, 2, slots=2)
    pair, nxt = [], []
    for s, a, s2, times in transitions:
        pair += [s * 2 + a] * times
        nxt += [s2] * times
    nxt_t = torch.tensor(nxt)
    model.update_from(torch.tensor(pair), nxt_t, -torch.ones(len(pair), dtype=torch.float64), nxt_t == n)
    return model


@pytest.mark.parametrize("start", ["wait", "go"])
def test_a_model_counted_to_the_true_odds_solves_to_the_textbook_values_from_any_policy(start):
    # "go" advances 3 times in 5 (p = 0.6), "wait" stays: V*(i) = -(n - i) / p, Q*(i, wait) = -1 + V*(i). Starting
    # at "wait" everywhere (a policy that never ends, -inf in the true chain) is fine: the pseudo-outcome makes
    # every policy proper
    n, p = 6, 0.6
    model = counted(n, [t for s in range(n) for t in ((s, 0, s + 1, 3), (s, 0, s, 2), (s, 1, s, 5))])
    policy = torch.full((n + 1,), 1 if start == "wait" else 0)
    Q, iterations = solve_learned(model, torch.zeros(n + 1, 2), policy, prior=1e-12, max_iter=50)
    V = torch.tensor([-(n - i) / p for i in range(n)], dtype=torch.float64)
    assert iterations < 50  # converged: the last iteration changed nothing
    assert torch.allclose(Q[:n, 0], V, rtol=1e-9) and torch.allclose(Q[:n, 1], V - 1, rtol=1e-9)
    assert torch.equal(Q[n], torch.zeros(2, dtype=torch.float64))  # the goal: never tried, its initial values


def test_untried_pairs_keep_their_initial_values_and_an_unseen_way_out_is_finite_not_minus_infinity():
    n, init, prior = 3, 5.0, 0.01
    # state 1: only "go" tried, once, and it stayed: Q = (1 x (-1 + V(1)) + prior x init) / (1 + prior) with
    # V(1) = init (its untried "wait")
    model = counted(n, [(1, 0, 1, 1)])
    Q, _ = solve_learned(model, torch.full((n + 1, 2), init), torch.zeros(n + 1, dtype=torch.long), prior=prior)
    assert Q[1, 1].item() == init and torch.equal(Q[0], torch.full((2,), init, dtype=torch.float64))
    assert Q[1, 0].item() == pytest.approx((-1 + init + prior * init) / (1 + prior), rel=1e-12)
    # both pairs of state 0 tried once, each staying: no way out seen. The true chain would say -inf (no policy
    # ends); the model says V = (-1 + V + prior x init) / (1 + prior), so V = init - 1 / prior: finite, far below
    model = counted(n, [(0, 0, 0, 1), (0, 1, 0, 1)])
    Q, _ = solve_learned(model, torch.full((n + 1, 2), init), torch.zeros(n + 1, dtype=torch.long), prior=prior)
    assert Q[0].max().item() == pytest.approx(init - 1 / prior, rel=1e-9)


def test_solve_learned_refuses_a_prior_that_is_not_positive():
    with pytest.raises(ValueError, match="prior"):
        solve_learned(counted(2, [(0, 0, 1, 1)]), torch.zeros(3, 2), torch.zeros(3, dtype=torch.long), prior=0.0)


@pytest.mark.parametrize("solve_every", [0, 2])
def test_the_engine_sets_its_table_to_the_solve_every_c_calls_and_only_then(solve_every):
    # no TD step (alpha 0) and no planning: only the solves move the table off its initial values
    from pipeline.envs.maze import MazeModel
    from pipeline.envs.maze.layout import prim_maze
    from pipeline.tabular.engine import TabularEngine
    from pipeline.tabular.mdp import FiniteMDP

    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(9, seed=3)), 0.6, 400)
    table = torch.full((81, 4), 10.0)
    engine = TabularEngine(
        mdp, table, num_envs=4, alpha=0.0, gamma=1.0, solve_every=solve_every, seed=0, steps_per_call=32, compile="off"
    )
    engine.run_call()
    assert torch.equal(table, torch.full((81, 4), 10.0))  # one call: no solve yet
    engine.run_call()
    if not solve_every:
        assert engine.model is None and torch.equal(table, torch.full((81, 4), 10.0))
        return
    tried = engine.model.count.view(81, 4, -1).sum(-1) > 0
    # the solve from the flat table's greedy policy (the first action): tried pairs below, untried ones at 10
    expected, _ = solve_learned(engine.model, torch.full((81, 4), 10.0), torch.zeros(81, dtype=torch.long))
    assert tried.any() and (table[tried] < 10.0).all() and (table[~tried] == 10.0).all()
    assert torch.allclose(table.double()[tried], expected[tried], rtol=1e-5)
