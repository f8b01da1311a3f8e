import gymnasium as gym
import pytest
import torch
from tensordict import TensorDict

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import layout_from_text, prim_maze
from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.qtable import explorative_policy, greedy_policy, q_value_module
from pipeline.tabular.dp import (
    expected_steps,
    gym_model,
    maze_model,
    min_expected_steps,
    policy_evaluation,
    uniform_policy,
    value_iteration,
)
from tests.envs.test_maze import TINY


def batch(s, a, r, s2, term):
    n = len(s)
    return TensorDict(
        {
            "observation": torch.tensor(s),
            "action": torch.tensor(a),
            ("next", "observation"): torch.tensor(s2),
            ("next", "reward"): torch.tensor(r, dtype=torch.float32)[:, None],
            ("next", "terminated"): torch.tensor(term)[:, None],
        },
        batch_size=[n],
    )


def sgd_step(qmodule, loss, data, alpha):
    opt = torch.optim.SGD(qmodule.parameters(), lr=alpha)
    out = loss(data)
    opt.zero_grad()
    out["loss_td"].backward()
    opt.step()
    return out


def test_q_learning_update_is_the_textbook_formula():
    q = q_value_module(4, 4)
    with torch.no_grad():
        q.module.tables[0, 2] = torch.tensor([1.0, 3.0, 2.0, 0.0])
        q.module.tables[0, 0, 1] = 0.5
    loss = TabularTDLoss(q, gamma=0.9)
    out = sgd_step(q, loss, batch([0, 1], [1, 2], [-1.0, 10.0], [2, 3], [False, True]), alpha=0.1)
    table = q.module.values
    assert table[0, 1].item() == pytest.approx(0.5 + 0.1 * (-1 + 0.9 * 3.0 - 0.5))
    assert table[1, 2].item() == pytest.approx(0.1 * 10.0)  # terminal: no bootstrap
    assert set(out.keys()) >= {"loss_td", "td_error", "q_mean"}


def test_duplicate_pairs_move_once_towards_the_mean_target():
    q = q_value_module(3, 2)
    loss = TabularTDLoss(q, gamma=0.0)
    sgd_step(q, loss, batch([0] * 50, [1] * 50, [1.0] * 25 + [3.0] * 25, [1] * 50, [False] * 50), alpha=0.1)
    assert q.module.values[0, 1].item() == pytest.approx(0.1 * 2.0)


def test_sarsa_and_double_q():
    q = q_value_module(3, 2)
    with torch.no_grad():
        q.module.tables[0, 1] = torch.tensor([4.0, 8.0])
    loss = TabularTDLoss(q, gamma=0.5, rule="sarsa")
    # [1, 2] in time: s0 -a1-> s1, then a0 taken in s1; SARSA bootstraps on Q(s1, a0) = 4
    data = batch([0, 1], [1, 0], [0.0, 0.0], [1, 2], [False, False]).reshape(1, 2)
    sgd_step(q, loss, data, alpha=1.0)
    assert q.module.values[0, 1].item() == pytest.approx(0.5 * 4.0)
    q2 = q_value_module(3, 2, num_tables=2)
    loss2 = TabularTDLoss(q2, gamma=0.9, rule="double_q", seed=0)
    sgd_step(q2, loss2, batch([0] * 4, [0, 0, 1, 1], [1.0] * 4, [1] * 4, [False] * 4), alpha=1.0)
    assert q2.module.tables.detach().abs().sum() > 0
    with pytest.raises(ValueError, match="num_tables=2"):
        TabularTDLoss(q_value_module(3, 2), 0.9, rule="double_q")


def test_policies_and_gradients():
    q = q_value_module(5, 4)
    with torch.no_grad():
        q.module.tables[0, 3] = torch.tensor([0.0, 0.0, 5.0, 0.0])
    td = greedy_policy(q)(TensorDict(observation=torch.tensor([3, 3]), batch_size=[2]))
    assert td["action"].tolist() == [2, 2] and "action_value" in td.keys()
    explorer = explorative_policy(q, 1.0, 0.0, 0.5)
    explorer[-1].step(3)
    assert float(explorer[-1].eps) == pytest.approx(0.125)


def test_value_iteration_on_a_hand_solved_maze():
    env_model = MazeModel(layout_from_text(TINY))
    model = maze_model(env_model, slip=1.0)
    V, Q, _ = value_iteration(model, 0.9)
    s = lambda r, c: r * 5 + c  # noqa: E731
    entrances = env_model.entrances.tolist()
    assert entrances == [s(1, 1), s(1, 2), s(1, 3)]
    # entrance (1,1): V(2,3)=25, V(1,3)=-1+0.9*25, V(1,2)=-1+0.9*21.5, V(1,1)=-1+0.9*18.35
    assert V[0, s(2, 3)].item() == pytest.approx(25.0)
    assert V[0, s(1, 1)].item() == pytest.approx(15.515)
    # entrance (1,3): stepping back onto it from (1,2) costs -5
    assert V[2, s(1, 2)].item() == pytest.approx(-5 + 0.9 * 21.5)
    T = expected_steps(model, Q[0].argmax(-1))
    assert T[s(1, 1)].item() == pytest.approx(4.0)
    steps, _ = min_expected_steps(model)
    assert steps[s(1, 1)].item() == pytest.approx(4.0)


def test_frozenlake_values_known_and_policy_evaluation_consistent():
    model = gym_model(gym.make("FrozenLake-v1"))
    V, Q, _ = value_iteration(model, 0.99)
    assert V[0].item() == pytest.approx(0.5420, abs=1e-4)  # the known optimum of 4x4 slippery at 0.99
    assert V[14].item() == pytest.approx(0.8628, abs=1e-4)
    V_pi = policy_evaluation(model, Q.argmax(-1), 0.99)
    assert torch.allclose(V_pi, V, atol=1e-6)
    V_rand = policy_evaluation(model, uniform_policy(16, 4), 0.99)
    assert (V_rand <= V + 1e-9).all() and V_rand[0] < 0.05


def test_slippery_maze_optimum_beats_random():
    env_model = MazeModel(prim_maze(11, 0))
    model = maze_model(env_model, 0.6)
    V, Q, _ = value_iteration(model, 0.9)
    V_r = policy_evaluation(model, uniform_policy(121, 4), 0.9)
    e = env_model.entrances
    idx = torch.arange(len(e))
    assert (V[idx, e] > V_r[idx, e]).all()


def test_expected_steps_marks_states_that_can_reach_an_astronomically_long_one():
    from pipeline.tabular.dp import TabularModel

    # s0 -> s1 always; s1 ends with probability 1e-12 per step (expected 1e12 steps); s2 ends at once;
    # s3 -> s2, or s1 with probability 1e-6 (exactly 1e6 + 1 expected steps, but computed next to an
    # ill-conditioned state: in a maze such a neighbour came out ~100 steps below the minimum)
    nxt = torch.tensor([[[1, 1]], [[1, 1]], [[2, 2]], [[2, 1]]])
    prob = torch.tensor([[[1.0, 0.0]], [[1 - 1e-12, 1e-12]], [[1.0, 0.0]], [[1 - 1e-6, 1e-6]]], dtype=torch.float64)
    done = torch.tensor([[[False, False]], [[False, True]], [[True, True]], [[False, False]]])
    model = TabularModel(nxt, prob, torch.zeros(4, 1, 2, dtype=torch.float64), done)
    T = expected_steps(model, torch.zeros(4, dtype=torch.long))
    assert T[2].item() == 1.0
    assert torch.isinf(T[[0, 1, 3]]).all()  # none gets a round-off value from the ill-conditioned solve


OPTIMISTIC = 100.0  # every entry, the terminal state's included: a bootstrap through it would show


def terminal_and_truncated_batch():
    """s0 -a1-> s2 terminated, and s1 -a0-> s2 truncated (the time limit: done, not terminated), reward -1 each."""
    data = batch([0, 1], [1, 0], [-1.0, -1.0], [2, 2], [True, False])
    data["next", "truncated"] = torch.tensor([[False], [True]])
    data["next", "done"] = torch.tensor([[True], [True]])
    return data


@pytest.mark.parametrize("rule", ["q_learning", "double_q"])
def test_a_terminated_step_ignores_the_optimistic_next_state_and_a_truncated_one_bootstraps(rule):
    q = q_value_module(3, 2, num_tables=2 if rule == "double_q" else 1, init=OPTIMISTIC)
    sgd_step(q, TabularTDLoss(q, gamma=0.9, rule=rule), terminal_and_truncated_batch(), alpha=0.5)
    tables = q.module.tables.detach()
    terminated = OPTIMISTIC + 0.5 * (-1.0 - OPTIMISTIC)  # target r: 49.5
    truncated = OPTIMISTIC + 0.5 * (-1.0 + 0.9 * OPTIMISTIC - OPTIMISTIC)  # target r + gamma * 100: 94.5
    # Double Q moves the table its coin picks; the other keeps the initial value
    assert sorted(tables[:, 0, 1].tolist()) == sorted([terminated] + [OPTIMISTIC] * (len(tables) - 1))
    assert sorted(tables[:, 1, 0].tolist()) == sorted([truncated] + [OPTIMISTIC] * (len(tables) - 1))


def test_sarsa_ignores_the_optimistic_next_state_after_a_terminated_step():
    """One row in time: s0 -a1-> s2 terminated; the next episode starts at s1 (a0 -> s2); then a1 in s2. The
    first step's a' (a0, taken in the next episode) must not bootstrap it; the second bootstraps on Q(s2, a1)."""
    q = q_value_module(3, 2, init=OPTIMISTIC)
    data = batch([0, 1, 2], [1, 0, 1], [-1.0, -1.0, 0.0], [2, 2, 0], [True, False, False]).reshape(1, 3)
    sgd_step(q, TabularTDLoss(q, gamma=0.9, rule="sarsa"), data, alpha=0.5)
    table = q.module.values
    assert table[0, 1].item() == pytest.approx(OPTIMISTIC + 0.5 * (-1.0 - OPTIMISTIC))
    assert table[1, 0].item() == pytest.approx(OPTIMISTIC + 0.5 * (-1.0 + 0.9 * OPTIMISTIC - OPTIMISTIC))
    assert table[2, 1].item() == OPTIMISTIC  # the row's last step only supplies a'


def test_sarsa_bootstraps_a_truncated_step_on_the_greedy_value_its_next_action_is_the_next_episodes():
    """One row in time: s0 -a1-> s2 truncated (the time limit), the next episode from s1 (a0 -> s2), then a1 in s2.
    The truncated step's a' (a0, drawn in s1 of the next episode) is no action from s2: its target bootstraps on
    max_a Q(s2, a) instead; the second step still bootstraps on Q(s2, a1)."""
    q = q_value_module(3, 2, init=OPTIMISTIC)
    q.module.tables.data[0, 2] = torch.tensor([30.0, 70.0])  # Q(s2, .): the greedy value 70, a0's 30
    q.module.tables.data[0, 1, 0] = 10.0  # Q(s1, a0), the next episode's first pair
    data = batch([0, 1, 2], [1, 0, 1], [-1.0, -1.0, 0.0], [2, 2, 0], [False, False, False]).reshape(1, 3)
    data["next", "truncated"] = torch.tensor([[[True], [False], [False]]])
    sgd_step(q, TabularTDLoss(q, gamma=0.9, rule="sarsa"), data, alpha=0.5)
    table = q.module.values
    assert table[0, 1].item() == pytest.approx(OPTIMISTIC + 0.5 * (-1.0 + 0.9 * 70.0 - OPTIMISTIC))
    assert table[1, 0].item() == pytest.approx(10.0 + 0.5 * (-1.0 + 0.9 * 70.0 - 10.0))  # a' = a1 in s2
