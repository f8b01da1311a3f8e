import pytest
import torch
from tensordict import TensorDict

from pipeline.envs.maze import ENTRANCE_REWARD, WALL_REWARD, MazeModel
from pipeline.envs.maze_layout import layout_from_text, prim_maze
from pipeline.run.errors import ConfigError
from pipeline.tabular.engine import FusedQLearning
from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.qtable import q_value_module

# 5x5 with a 3x3 room: entrances are the free cells of row 1 (states 6, 7, 8), exit at state 18
ROOM = layout_from_text(["#####", "#...#", "#...#", "#..O#", "#####"])


def engine_on(layout, table, num_envs, **kw):
    args = dict(alpha=0.5, gamma=0.9, slip=0.6, max_steps=100, eps_init=0.0, seed=0, steps_per_call=1, compile=False)
    args.update(kw)
    return FusedQLearning(MazeModel(layout), table, num_envs=num_envs, **args)


def one_step(engine, pos, entrance, u_slip=0.0):
    """One step from given positions, greedy and intended moves (explore and slip uniforms set)."""
    B = len(pos)
    u = torch.zeros(1, 3, B)
    u[0, 0] = 1.0  # no exploration
    u[0, 1] = u_slip  # < slip: the intended move
    length = torch.zeros(B, dtype=torch.long)
    return engine._loop(engine.table, torch.tensor(pos), torch.tensor(entrance), length, torch.zeros(B),
                        torch.zeros((), dtype=torch.long), u, engine._limit(None),
                        engine._rates(engine.alpha, engine.eps_init, engine.eps_end))


def test_fused_update_is_the_loss_sgd_step_with_duplicates():
    q = q_value_module(25, 4)
    with torch.no_grad():
        q.module.tables[0, 7] = torch.tensor([-3.0, 2.0, -1.0, 0.5])  # greedy DOWN from 7 (to 12)
        q.module.tables[0, 12] = torch.tensor([0.0, 4.0, -2.0, 1.0])  # greedy DOWN from 12 (to 17)
        q.module.tables[0, 17] = torch.tensor([1.0, 0.0, 0.0, 6.0])  # greedy RIGHT from 17: the exit
    table = q.module.tables.data[0]
    before = table.clone()
    engine = engine_on(ROOM, table.clone(), 4)
    # agents at 7, 7 (a duplicate pair), 12 and 17; entrance 6 for all
    Q, pos, *_ = one_step(engine, [7, 7, 12, 17], [6, 6, 6, 6])
    # the same transitions through TabularTDLoss + SGD(lr=alpha)
    s, a, s2 = [7, 7, 12, 17], [1, 1, 1, 3], [12, 12, 17, 18]
    data = TensorDict({"observation": torch.tensor(s), "action": torch.tensor(a),
                       ("next", "observation"): torch.tensor(s2),
                       ("next", "reward"): torch.tensor([[-1.0], [-1.0], [-1.0], [25.0]]),
                       ("next", "terminated"): torch.tensor([[False], [False], [False], [True]])}, batch_size=[4])
    opt = torch.optim.SGD(q.parameters(), lr=0.5)
    TabularTDLoss(q, gamma=0.9)(data)["loss_td"].backward()
    opt.step()
    assert torch.allclose(Q, q.module.tables.data[0])
    assert not torch.equal(Q, before)
    assert Q[17, 3].item() == pytest.approx(6.0 + 0.5 * (25.0 - 6.0))  # terminal: no bootstrap
    # the agent that reached the exit was reset onto an entrance candidate
    assert pos[:3].tolist() == [12, 12, 17] and int(pos[3]) in (6, 7, 8)


def test_fused_rewards_walls_entrance_and_episode_log():
    engine = engine_on(ROOM, torch.zeros(25, 4), 3, alpha=0.0)
    # all-zero table: greedy is UP (first maximum); from 6 UP is a wall, from 12 UP is 7, from 13 UP is 8
    Q, pos, entrance, length, ret, finished, log, err, live = one_step(engine, [6, 12, 13], [6, 7, 6])
    assert ret.tolist() == [WALL_REWARD, ENTRANCE_REWARD, -1.0]
    assert pos.tolist() == [6, 7, 8] and length.tolist() == [1, 1, 1] and int(finished) == 0
    assert log[0, 0].isnan().all()  # nobody finished
    # truncation at max_steps ends the episode, logs return and length, resets the agent
    engine = engine_on(ROOM, torch.zeros(25, 4), 1, max_steps=1)
    Q, pos, entrance, length, ret, finished, log, err, live = one_step(engine, [12], [6])
    assert int(finished) == 1 and log[0, :, 0].tolist() == [-1.0, 1.0, 0.0]  # return, length, not terminated
    assert length.tolist() == [0] and int(pos[0]) == int(entrance[0]) and int(pos[0]) in (6, 7, 8)


def test_fused_slip_frequency():
    # from the room's centre every move is free: count how often the move differs from the intended one
    engine = engine_on(ROOM, torch.zeros(25, 4), 20000, alpha=0.0)
    u = torch.rand(1, 3, 20000, generator=torch.Generator().manual_seed(1))
    u[0, 0] = 1.0
    start = torch.full((20000,), 12)
    _, pos, *_ = engine._loop(engine.table, start, torch.full((20000,), 6), torch.zeros(20000, dtype=torch.long),
                              torch.zeros(20000), torch.zeros((), dtype=torch.long), u, engine._limit(None),
                              engine._rates(0.0, 0.0, 0.0))
    tol = lambda p: 4 * (p * (1 - p) / 20000) ** 0.5  # noqa: E731
    assert abs((pos == 7).float().mean().item() - 0.6) < tol(0.6)  # greedy UP from 12 is 7
    for cell in (17, 11, 13):  # each other move with (1 - slip) / 3
        assert abs((pos == cell).float().mean().item() - 0.4 / 3) < tol(0.4 / 3)
    # epsilon 1 without slip: the random action is uniform over the four
    engine = engine_on(ROOM, torch.zeros(25, 4), 20000, alpha=0.0, slip=1.0)
    u[0, 0] = torch.rand(20000, generator=torch.Generator().manual_seed(2))
    _, pos, *_ = engine._loop(engine.table, start, torch.full((20000,), 6), torch.zeros(20000, dtype=torch.long),
                              torch.zeros(20000), torch.zeros((), dtype=torch.long), u, engine._limit(None),
                              engine._rates(0.0, 1.0, 1.0))
    for cell in (7, 17, 11, 13):
        assert abs((pos == cell).float().mean().item() - 0.25) < tol(0.25)


def test_compiled_equals_eager_and_same_seed_same_numbers():
    layout = prim_maze(9, seed=3)
    runs = []
    for compile in (False, True, True):
        table = torch.zeros(81, 4)
        engine = FusedQLearning(MazeModel(layout), table, num_envs=8, alpha=0.1, gamma=0.9, slip=0.6,
                                max_steps=400, seed=5, steps_per_call=64, compile=compile)
        engine.compile_now()
        batches = [engine.run_call() for _ in range(10)]
        runs.append((table, torch.cat([b["episode_reward"] for b in batches]), engine.finished))
    (q0, r0, n0), (q1, r1, n1), (q2, r2, n2) = runs
    assert n0 > 5 and n0 == n1 == n2
    assert torch.equal(r0, r1) and torch.equal(r1, r2)
    assert torch.equal(q0, q1) and torch.equal(q1, q2)
    assert (q0 != 0).any()


def test_fused_refuses_bad_arguments():
    with pytest.raises(ConfigError, match="shape"):
        engine_on(ROOM, torch.zeros(24, 4), 2)
    with pytest.raises(ConfigError, match="num_envs"):
        engine_on(ROOM, torch.zeros(25, 4), 0)
    for bad in ({"decay": 0.0}, {"slip": 1.5}, {"gamma": 1.0}, {"alpha": -0.1}, {"eps_init": 0.1, "eps_end": 0.5}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            engine_on(ROOM, torch.zeros(25, 4), 2, **bad)


def test_learning_stops_at_the_episode_budget():
    layout = prim_maze(7, seed=1)
    table = torch.zeros(49, 4)
    engine = FusedQLearning(MazeModel(layout), table, num_envs=4, alpha=0.1, gamma=0.9, slip=0.6, max_steps=200,
                            seed=2, steps_per_call=512, compile=False)
    batch = engine.run_call(episodes=3)
    assert 3 <= engine.finished <= 6 and len(batch["episode_reward"]) == engine.finished  # 4 may end on one step
    assert 0 < int(batch["frames"]) < 512 * 4
    frozen = table.clone()
    batch = engine.run_call(episodes=3)
    assert torch.equal(table, frozen) and int(batch["frames"]) == 0 and len(batch["episode_reward"]) == 0


def test_failed_compilation_falls_back_to_the_same_eager_loop():
    layout = prim_maze(7, seed=1)
    tables = []
    for broken in (False, True):
        table = torch.zeros(49, 4)
        engine = FusedQLearning(MazeModel(layout), table, num_envs=4, alpha=0.1, gamma=0.9, slip=0.6,
                                max_steps=200, seed=2, steps_per_call=64, compile=broken)
        if broken:
            def no_compiler(*args):
                raise RuntimeError("C++ compile error: cc not found")
            engine._call = no_compiler
            with pytest.warns(RuntimeWarning, match="running it eagerly"):
                engine.compile_now()
            assert not engine.compiled
        for _ in range(3):
            engine.run_call()
        tables.append(table)
    assert torch.equal(tables[0], tables[1]) and (tables[0] != 0).any()


def test_greedy_evaluation_reuses_the_table_without_changing_it():
    # a table that walks the room's agents to the exit: DOWN until row 3, then RIGHT
    table = torch.zeros(25, 4)
    for s in (6, 7, 8, 11, 12, 13):
        table[s, 1] = 1.0
    for s in (16, 17):
        table[s, 3] = 1.0
    engine = engine_on(ROOM, table, 8, steps_per_call=64, slip=1.0)
    before = table.clone()
    out = engine.evaluate_greedy(20, seed=3)
    assert torch.equal(table, before) and engine.finished == 0
    assert out["success"].shape == (20,) and out["success"].all()
    # from 6, 7, 8: 2 steps down and 2, 1 or 0 steps right (8 is above the exit's column)
    assert set(out["step_count"].tolist()) <= {2, 3, 4}
    assert (out["episode_reward"] == -1.0 * (out["step_count"] - 1) + 25.0).all()
    # a table that walks into the top wall never succeeds: every episode is truncated at max_steps
    out = engine_on(ROOM, torch.zeros(25, 4), 8, steps_per_call=64, slip=1.0, max_steps=50).evaluate_greedy(8, seed=0)
    assert not out["success"].any() and (out["step_count"] == 50).all()
    again = engine.evaluate_greedy(20, seed=3)
    assert torch.equal(again["step_count"], engine.evaluate_greedy(20, seed=3)["step_count"])  # same seed, same starts
