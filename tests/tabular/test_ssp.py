"""The stochastic shortest path solvers against cases solved by hand."""

import math

import pytest
import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import layout_from_text
from pipeline.run.errors import ConfigError
from pipeline.tabular import ssp
from pipeline.tabular.dp import TabularModel, expected_steps, min_expected_steps, policy_evaluation, value_iteration
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import check_ssp, score_policy, solve_optimum


def chain(n: int, p: float) -> TabularModel:
    """States 0..n-1 and the goal n: action 0 ("go") advances with probability p, else stays; action 1
    ("wait") stays. Every step pays -1; reaching the goal ends the episode. The textbook answer: from state i
    the fewest expected steps are (n - i) / p (a geometric number of tries per state), and "wait" never ends."""
    S = n + 1
    nxt = torch.zeros(S, 2, 2, dtype=torch.long)
    prob = torch.zeros(S, 2, 2, dtype=torch.float64)
    for s in range(S):
        nxt[s, 0] = torch.tensor([min(s + 1, n), s])
        prob[s, 0] = torch.tensor([p, 1 - p], dtype=torch.float64)
        nxt[s, 1] = s
        prob[s, 1] = torch.tensor([1.0, 0.0], dtype=torch.float64)
    done = nxt == n
    done[n] = True  # the goal itself is absorbing
    return TabularModel(nxt, prob, -torch.ones(S, 2, 2, dtype=torch.float64), done)


@pytest.mark.parametrize("p", [1.0, 0.6, 0.25])
def test_chain_fewest_steps_and_values_are_the_textbook_ones(p):
    n = 6
    model = chain(n, p)
    steps, policy = min_expected_steps(model)
    hand = torch.tensor([(n - i) / p for i in range(n)], dtype=torch.float64)
    assert torch.allclose(steps[:n], hand, rtol=1e-12)
    assert (policy[:n] == 0).all()
    # undiscounted: the value of "go" is minus its expected steps; "wait" never ends, so it is worth -inf
    assert torch.allclose(policy_evaluation(model, policy, 1.0)[:n], -hand, rtol=1e-12)
    wait = torch.ones(n + 1, dtype=torch.long)
    assert math.isinf(float(expected_steps(model, wait)[0]))
    assert float(policy_evaluation(model, wait, 1.0)[0]) == -math.inf
    # value iteration at gamma 1 from a proper policy's value reaches the same fixed point
    V, Q, _ = value_iteration(model, 1.0, tol=1e-12, init=torch.zeros(n + 1), horizon=float(hand.max()))
    assert torch.allclose(V[:n], -hand, rtol=1e-8)
    with pytest.raises(ValueError, match="horizon"):
        value_iteration(model, 1.0)


def test_proper_policy_and_policy_iteration_from_it():
    model = chain(5, 0.5)
    start = ssp.proper_policy(model)
    assert (start[:5] == 0).all()
    V, policy, iterations = ssp.policy_iteration(model, -torch.ones(6, 2, dtype=torch.float64), start)
    assert iterations == 1 and torch.allclose(V[:5], -torch.tensor([10.0, 8, 6, 4, 2], dtype=torch.float64))


def test_a_slippery_corridor_by_hand():
    """Maze cells 1 and 2 of row 1, the exit at 3; RIGHT moves as intended with p, else UP, DOWN (walls: stay)
    or LEFT, each (1 - p) / 3. With q = (1 - p) / 3: T2 = (1 + q / p) / p and T1 = 1 / p + T2."""
    layout = layout_from_text(["#####", "#..O#", "#####", "#####", "#####"])
    p, q = 0.6, 0.4 / 3
    mdp = FiniteMDP.from_maze(MazeModel(layout), p, 1000)
    steps, policy = min_expected_steps(mdp.dp_model)
    t2 = (1 + q / p) / p  # 2.037...; the maze holds its move probabilities in float32, hence rel 1e-6
    assert float(steps[7]) == pytest.approx(t2, rel=1e-6)
    assert float(steps[6]) == pytest.approx(1 / p + t2, rel=1e-6)
    assert int(policy[6]) == int(policy[7]) == 3  # RIGHT
    # at gamma 1 V*'s own greedy policy is that path, and its score is exact
    opt = solve_optimum(mdp, 1.0)
    assert opt.vstar_greedy_expected_steps == pytest.approx(opt.optimal_expected_steps, rel=1e-9)
    score = score_policy(mdp, opt, opt.fewest_policy, 1.0)
    assert score["steps_ratio"] == pytest.approx(1.0) and score["greedy_success_rate"] == pytest.approx(1.0)
    assert score["value_gap"] == pytest.approx(0.0, abs=1e-6)


def test_gamma_one_is_refused_where_steps_are_free():
    model = chain(3, 0.5)
    free = TabularModel(model.next, model.prob, torch.zeros_like(model.reward), model.done)
    mdp = FiniteMDP(
        free.next,
        free.prob,
        free.reward,
        free.done,
        free.done,
        torch.tensor([0]),
        torch.ones(1, dtype=torch.float64),
        50,
    )
    with pytest.raises(ConfigError, match="gamma 1"):
        check_ssp(mdp)


STEP, GAMBLE, WAIT = 0, 1, 2


def walk_or_gamble(n: int = 4, q: float = 1 / 8) -> TabularModel:
    """States 0..n-1 and the goal n: STEP advances one state, GAMBLE ends the episode with probability q (else
    stays), WAIT stays. Every step pays -1. By hand: STEP everywhere is the optimum, n - i steps from i (n < 1 / q,
    the gamble's expected 8), and WAIT never ends. The proper start policy of :func:`ssp.proper_policy` takes the
    action most likely to end the episode, GAMBLE, everywhere but n - 1: proper, but twice as slow or worse; and
    policy iteration can fix only one state per improvement (STEP from i pays only once i + 1 steps)."""
    S = n + 1
    nxt = torch.zeros(S, 3, 2, dtype=torch.long)
    prob = torch.zeros(S, 3, 2, dtype=torch.float64)
    for s in range(S):
        nxt[s, STEP] = min(s + 1, n)
        prob[s, STEP] = torch.tensor([1.0, 0.0], dtype=torch.float64)
        nxt[s, GAMBLE] = torch.tensor([n, s])
        prob[s, GAMBLE] = torch.tensor([q, 1 - q], dtype=torch.float64)
        nxt[s, WAIT] = s
        prob[s, WAIT] = torch.tensor([1.0, 0.0], dtype=torch.float64)
    done = nxt == n
    done[n] = True  # the goal itself is absorbing
    return TabularModel(nxt, prob, -torch.ones(S, 3, 2, dtype=torch.float64), done)


def test_policy_iteration_improves_a_proper_but_poor_start_state_by_state_to_the_optimum():
    n = 4
    model = walk_or_gamble(n)
    start = ssp.proper_policy(model)
    assert start[:n].tolist() == [GAMBLE, GAMBLE, GAMBLE, STEP]
    assert policy_evaluation(model, start, 1.0)[:n].tolist() == pytest.approx([-8.0, -8.0, -8.0, -1.0], abs=1e-9)
    V, policy, iterations = ssp.policy_iteration(model, -torch.ones(n + 1, 3, dtype=torch.float64), start)
    assert policy[:n].tolist() == [STEP] * n
    assert V[:n].tolist() == pytest.approx([-4.0, -3.0, -2.0, -1.0], abs=1e-9)
    # states 2, 1, 0 improve in turn (one an iteration), then one more evaluation finds nothing better
    assert iterations - 1 == 3
    # the fewest expected steps go through the same iteration from the same start
    steps, fewest = min_expected_steps(model)
    assert not torch.equal(fewest[:n], start[:n]) and fewest[:n].tolist() == [STEP] * n
    assert steps[:n].tolist() == pytest.approx([4.0, 3.0, 2.0, 1.0], abs=1e-9)


def test_policy_iteration_from_an_improper_start_reaches_the_same_optimum():
    """WAIT everywhere never ends (worth -inf); one improvement makes it proper (GAMBLE, and STEP next to the
    goal), then the three of the proper start follow."""
    n = 4
    model = walk_or_gamble(n)
    wait = torch.full((n + 1,), WAIT, dtype=torch.long)
    assert torch.isinf(policy_evaluation(model, wait, 1.0)[:n]).all()
    V, policy, iterations = ssp.policy_iteration(model, -torch.ones(n + 1, 3, dtype=torch.float64), wait)
    assert policy[:n].tolist() == [STEP] * n
    assert V[:n].tolist() == pytest.approx([-4.0, -3.0, -2.0, -1.0], abs=1e-9)
    assert iterations - 1 == 4
