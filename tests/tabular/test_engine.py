import pytest
import torch
from tensordict import TensorDict

from pipeline.envs.maze import ENTRANCE_REWARD, WALL_REWARD, MazeModel
from pipeline.envs.maze.layout import layout_from_text, prim_maze
from pipeline.losses.dyna import DynaPlanningLoss
from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.dyna import DynaModel, VisitCounts
from pipeline.modules.qtable import q_value_module
from pipeline.run.errors import ConfigError
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP

# 5x5 with a 3x3 room: entrances are the free cells of row 1 (states 6, 7, 8), exit at state 18
ROOM = layout_from_text(["#####", "#...#", "#...#", "#..O#", "#####"])


def room_mdp(slip=0.6, max_steps=100, layout=ROOM):
    return FiniteMDP.from_maze(MazeModel(layout), slip, max_steps)


def engine_on(mdp, table, num_envs, **kw):
    args = dict(alpha=0.5, gamma=0.9, eps_init=0.0, seed=0, steps_per_call=1, compile="off")
    args.update(kw)
    return TabularEngine(mdp, table, num_envs=num_envs, **args)


def intended(mdp, pos, actions):
    """Outcome uniforms that pick the intended move of ``actions`` from ``pos`` (the middle of its interval)."""
    prob = mdp.prob[torch.tensor(pos), torch.tensor(actions)]  # [B, K]
    cum = prob.cumsum(-1)
    k = torch.tensor(actions)
    return (cum[torch.arange(len(pos)), k] - prob[torch.arange(len(pos)), k] / 2).float()


def one_step(engine, pos, start, u_outcome, visits=None):
    """One step from given positions, greedy (no exploration), with the given outcome uniforms."""
    B = len(pos)
    u = torch.zeros(1, 3, B)
    u[0, 0] = 1.0  # no exploration
    u[0, 1] = u_outcome
    visits = torch.zeros(engine.table.numel(), dtype=torch.float64) if visits is None else visits
    return engine._loop(
        engine.table,
        torch.tensor(pos),
        torch.tensor(start),
        torch.zeros(B, dtype=torch.long),
        torch.zeros(B),
        torch.zeros((), dtype=torch.long),
        visits,
        u,
        engine._limit(None),
        engine._rates(engine.alpha, engine.eps_init, engine.eps_end),
    )


def hand_table():
    q = q_value_module(25, 4)
    with torch.no_grad():
        q.module.tables[0, 7] = torch.tensor([-3.0, 2.0, -1.0, 0.5])  # greedy DOWN from 7 (to 12)
        q.module.tables[0, 12] = torch.tensor([0.0, 4.0, -2.0, 1.0])  # greedy DOWN from 12 (to 17)
        q.module.tables[0, 17] = torch.tensor([1.0, 0.0, 0.0, 6.0])  # greedy RIGHT from 17: the exit
    return q


def room_batch():
    s, a, s2 = [7, 7, 12, 17], [1, 1, 1, 3], [12, 12, 17, 18]
    return TensorDict(
        {
            "observation": torch.tensor(s),
            "action": torch.tensor(a),
            ("next", "observation"): torch.tensor(s2),
            ("next", "reward"): torch.tensor([[-1.0], [-1.0], [-1.0], [25.0]]),
            ("next", "terminated"): torch.tensor([[False], [False], [False], [True]]),
        },
        batch_size=[4],
    )


@pytest.mark.parametrize("bonus", [0.0, 2.0])
def test_engine_update_is_the_loss_sgd_step_with_duplicates_and_bonus(bonus):
    q = hand_table()
    mdp = room_mdp()
    engine = engine_on(mdp, q.module.tables.data[0].clone(), 4, bonus=bonus)
    # agents at 7, 7 (a duplicate pair), 12 and 17; start 6 for all; every move as intended
    pos = [7, 7, 12, 17]
    Q, new_pos, *_ = one_step(engine, pos, [6] * 4, intended(mdp, pos, [1, 1, 1, 3]))
    # the same transitions through the chain's definition: visits, TabularTDLoss, SGD(lr=alpha)
    data = room_batch()
    visits = VisitCounts(25, 4)
    visits.update(data)
    opt = torch.optim.SGD(q.parameters(), lr=0.5)
    TabularTDLoss(q, gamma=0.9, bonus=bonus, visits=visits)(data)["loss_td"].backward()
    opt.step()
    assert torch.allclose(Q, q.module.tables.data[0])
    assert Q[17, 3].item() == pytest.approx(6.0 + 0.5 * (25.0 + bonus - 6.0))  # terminal: no bootstrap
    # the agent that reached the exit was reset onto an entrance
    assert new_pos[:3].tolist() == [12, 12, 17] and int(new_pos[3]) in (6, 7, 8)


def test_a_terminated_step_ignores_the_optimistic_exit_and_a_truncated_one_bootstraps():
    """Every entry 100 (the exit's own row included), greedy RIGHT from 17 onto the exit and DOWN from 12 to 17
    (101); max_steps 1, so the second agent's episode is truncated. The exit's 100 must not reach 17's target;
    17's 101 must reach 12's."""
    mdp = room_mdp(max_steps=1)
    table = torch.full((25, 4), 100.0)
    table[17, 3] = table[12, 1] = 101.0
    engine = engine_on(mdp, table.clone(), 2)
    pos = [17, 12]
    Q, _, _, _, _, finished, _, _, _, log, _ = one_step(engine, pos, [6, 6], intended(mdp, pos, [3, 1]))
    assert int(finished) == 2 and log[0, 2].tolist() == [1.0, 0.0]  # the exit a success, the other truncated
    assert Q[17, 3].item() == pytest.approx(101.0 + 0.5 * (25.0 - 101.0))  # target r = 25: 63
    assert Q[12, 1].item() == pytest.approx(101.0 + 0.5 * (-1.0 + 0.9 * 101.0 - 101.0))  # 95.45
    changed = torch.zeros(25, 4, dtype=torch.bool)
    changed[17, 3] = changed[12, 1] = True
    assert torch.equal(Q[~changed], table[~changed])


def test_planning_ignores_the_optimistic_exit_after_a_terminated_transition():
    model = DynaModel(25, 4, slots=4)
    model.update(room_batch())  # (7, DOWN) -> 12 twice, (12, DOWN) -> 17, (17, RIGHT) -> the exit, 25
    engine = engine_on(room_mdp(), torch.full((25, 4), 100.0), 4, planning=1, model_slots=4)
    engine.model.load_state_dict(model.state_dict())
    u = torch.tensor([[0.9, 0.9, 0.5, 0.5]])  # the third visited pair (17, RIGHT) twice, the second (12, DOWN) twice
    none = torch.full((1, 4), -1)  # no pairs to replay (the engine's replay is off)
    Q = engine._plan(
        engine.table, torch.zeros(100, dtype=torch.float64), *engine.model.tensors(), u, torch.tensor(True), none
    )
    assert Q[17, 3].item() == pytest.approx(25.0)  # step size 1: set to the target r
    assert Q[12, 1].item() == pytest.approx(-1.0 + 0.9 * 100.0)
    assert Q[7, 1].item() == 100.0  # not drawn


def test_planning_round_is_the_planning_loss_sgd_step():
    q = hand_table()
    model = DynaModel(25, 4, slots=4)
    data = room_batch()
    model.update(data)
    model.update(data[:1].apply(lambda x: x.clone()).set(("next", "observation"), torch.tensor([7])))  # a slip
    assert model.num_visited.item() == 3  # (7, DOWN), (12, DOWN), (17, RIGHT)
    counts = model.count.view(100, 4)[7 * 4 + 1]
    assert sorted(counts.tolist()) == [0.0, 0.0, 1.0, 2.0]
    mdp = room_mdp()
    engine = engine_on(mdp, q.module.tables.data[0].clone(), 4, planning=1, model_slots=4)
    engine.model.load_state_dict(model.state_dict())
    u = torch.rand(1, 8, generator=torch.Generator().manual_seed(0))
    u[0, 0] = 0.1  # the first visited pair: (7, DOWN)
    none = torch.full((1, 4), -1)  # no pairs to replay (the engine's replay is off)
    Q = engine._plan(
        engine.table, torch.zeros(100, dtype=torch.float64), *engine.model.tensors(), u, torch.tensor(True), none
    )
    pairs = model.sample_pairs(u[0])
    opt = torch.optim.SGD(q.parameters(), lr=1.0)
    DynaPlanningLoss(q, model, gamma=0.9)(pairs)["loss_planning"].backward()
    opt.step()
    assert torch.allclose(Q, q.module.tables.data[0])
    # (7, DOWN): 2 of 3 outcomes to 12, 1 back to 7; reward -1 each
    expected = -1.0 + 0.9 * (2 / 3 * 4.0 + 1 / 3 * 2.0)
    assert Q[7, 1].item() == pytest.approx(expected)


def test_engine_rewards_walls_entrance_and_episode_log():
    mdp = room_mdp()
    engine = engine_on(mdp, torch.zeros(25, 4), 3, alpha=0.0)
    # all-zero table: greedy is UP (first maximum); from 6 UP is a wall, from 12 UP is 7, from 13 UP is 8
    pos = [6, 12, 13]
    Q, pos, start, length, ret, finished, visits, err, live, log, _ = one_step(
        engine, pos, [6, 7, 6], intended(mdp, pos, [0, 0, 0])
    )
    assert ret.tolist() == [WALL_REWARD, ENTRANCE_REWARD, -1.0]
    assert pos.tolist() == [6, 7, 8] and length.tolist() == [1, 1, 1] and int(finished) == 0
    assert log[0, 0].isnan().all()  # nobody finished
    # truncation at max_steps ends the episode, logs return and length, resets the agent
    engine = engine_on(room_mdp(max_steps=1), torch.zeros(25, 4), 1)
    Q, pos, start, length, ret, finished, visits, err, live, log, _ = one_step(
        engine, [12], [6], intended(mdp, [12], [0])
    )
    assert int(finished) == 1 and log[0, :, 0].tolist() == [-1.0, 1.0, 0.0]  # return, length, not a success
    assert length.tolist() == [0] and int(pos[0]) == int(start[0]) and int(pos[0]) in (6, 7, 8)


def test_outcome_frequencies_within_binomial_tolerance():
    mdp = room_mdp()
    n = 20000
    engine = engine_on(mdp, torch.zeros(25, 4), n, alpha=0.0)
    u = torch.rand(n, generator=torch.Generator().manual_seed(1))
    _, pos, *_ = one_step(engine, [12] * n, [6] * n, u)
    tol = lambda p: 4 * (p * (1 - p) / n) ** 0.5  # noqa: E731
    assert abs((pos == 7).float().mean().item() - 0.6) < tol(0.6)  # greedy UP from 12 is 7
    for cell in (17, 11, 13):  # each other move with (1 - slip) / 3
        assert abs((pos == cell).float().mean().item() - 0.4 / 3) < tol(0.4 / 3)
    # FrozenLake from gymnasium's own P: outcome frequencies of (state 5's neighbour 6, LEFT) match P
    fl = FiniteMDP.from_gym("FrozenLake-v1")
    engine = engine_on(fl, torch.zeros(16, 4), n, alpha=0.0)
    _, pos, *_ = one_step(engine, [6] * n, [0] * n, torch.rand(n, generator=torch.Generator().manual_seed(2)))
    for p, s2 in [(p, s2) for p, s2, _, _ in __import__("gymnasium").make("FrozenLake-v1").unwrapped.P[6][0]]:
        if s2 in (5, 7):  # holes: the episode ended and the agent restarted at 0
            s2 = 0
        assert abs((pos == s2).float().mean().item() - p) < tol(p) + (p if s2 == 0 else 0)


def test_epsilon_one_draws_uniform_actions():
    mdp = room_mdp(slip=1.0)
    n = 20000
    engine = engine_on(mdp, torch.zeros(25, 4), n, alpha=0.0, eps_init=1.0, eps_end=1.0)
    u = torch.zeros(1, 3, n)
    u[0, 0] = torch.rand(n, generator=torch.Generator().manual_seed(2))
    out = engine._loop(
        engine.table,
        torch.full((n,), 12),
        torch.full((n,), 6),
        torch.zeros(n, dtype=torch.long),
        torch.zeros(n),
        torch.zeros((), dtype=torch.long),
        torch.zeros(100, dtype=torch.float64),
        u,
        engine._limit(None),
        engine._rates(0.0, 1.0, 1.0),
    )
    tol = 4 * (0.25 * 0.75 / n) ** 0.5
    for cell in (7, 17, 11, 13):
        assert abs((out[1] == cell).float().mean().item() - 0.25) < tol


@pytest.mark.parametrize(
    "planning,bonus,replay,solve_every", [(0, 0.0, False, 0), (2, 0.5, False, 0), (2, 0.0, True, 0), (2, 0.0, True, 3)]
)
def test_compiled_equals_eager_and_same_seed_same_numbers(planning, bonus, replay, solve_every):
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(9, seed=3)), 0.6, 400)
    runs = []
    for compile in ("off", "on", "on"):
        table = torch.zeros(81, 4)
        engine = TabularEngine(
            mdp,
            table,
            num_envs=8,
            alpha=0.1,
            gamma=0.9,
            seed=5,
            steps_per_call=64,
            compile=compile,
            planning=planning,
            bonus=bonus,
            replay=replay,
            solve_every=solve_every,
        )
        engine.compile_now()
        batches = [engine.run_call() for _ in range(10)]
        runs.append((table, torch.cat([b["episode_reward"] for b in batches]), engine.finished))
    (q0, r0, n0), (q1, r1, n1), (q2, r2, n2) = runs
    assert n0 > 5 and n0 == n1 == n2
    assert torch.equal(r0, r1) and torch.equal(r1, r2)
    assert torch.allclose(q0, q1) and torch.equal(q1, q2)
    assert (q0 != 0).any()


def test_engine_refuses_bad_arguments():
    mdp = room_mdp()
    with pytest.raises(ConfigError, match="shape"):
        engine_on(mdp, torch.zeros(24, 4), 2)
    with pytest.raises(ConfigError, match="num_envs"):
        engine_on(mdp, torch.zeros(25, 4), 0)
    with pytest.raises(ConfigError, match="planning"):
        engine_on(mdp, torch.zeros(25, 4), 2, planning=-1)
    with pytest.raises(ConfigError, match="sweeps"):
        engine_on(mdp, torch.zeros(25, 4), 2, sweeps=-1)
    for bad in (
        {"decay": 0.0},
        {"gamma": 1.5},
        {"alpha": -0.1},
        {"eps_init": 0.1, "eps_end": 0.5},
        {"bonus": float("nan")},
    ):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            engine_on(mdp, torch.zeros(25, 4), 2, **bad)


def test_learning_stops_at_the_episode_budget():
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(7, seed=1)), 0.6, 200)
    table = torch.zeros(49, 4)
    engine = engine_on(mdp, table, 4, alpha=0.1, eps_init=1.0, seed=2, steps_per_call=512, planning=1)
    batch = engine.run_call(episodes=3)
    assert 3 <= engine.finished <= 6 and len(batch["episode_reward"]) == engine.finished  # 4 may end on one step
    assert 0 < int(batch["frames"]) < 512 * 4
    frozen = table.clone()
    batch = engine.run_call(episodes=3)
    assert torch.equal(table, frozen) and int(batch["frames"]) == 0 and len(batch["episode_reward"]) == 0


def test_failed_compilation_falls_back_to_the_same_eager_loop():
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(7, seed=1)), 0.6, 200)
    tables = []
    for broken in (False, True):
        table = torch.zeros(49, 4)
        engine = engine_on(
            mdp, table, 4, alpha=0.1, eps_init=1.0, seed=2, steps_per_call=64, compile="on" if broken else "off"
        )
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


def test_auto_compile_waits_until_eager_calls_cost_what_compiling_would():
    from pipeline.tabular.compiling import COMPILE_SECONDS, EAGER_SLOWDOWN

    engine = engine_on(room_mdp(), torch.zeros(25, 4), 2, compile="auto")
    assert engine.auto and not engine.compiled
    # below the compile's cost in eager seconds: stay eager, whatever is left
    assert not engine._compile_pays(0.5 * COMPILE_SECONDS, episodes=10**6)
    # past it with no episode finished (the pace unknown), or with no episode limit: compile
    assert engine._compile_pays(0.6 * COMPILE_SECONDS, episodes=10**6)
    assert engine._compile_pays(0.0, episodes=None)
    # past it, but at the pace so far what is left costs less eagerly than compiling and running it compiled
    engine.state["finished"] = torch.tensor(900)
    left_eager = engine.eager_seconds * 100 / 900  # 100 episodes left at the pace of the 900 so far
    assert left_eager < COMPILE_SECONDS + left_eager / EAGER_SLOWDOWN
    assert not engine._compile_pays(0.0, episodes=1000)
    assert not engine._compile_pays(0.0, episodes=900)  # nothing left
    assert engine._compile_pays(0.0, episodes=10**6)  # much left at that pace


def test_auto_compile_is_reached_from_run_call_only_when_it_pays(monkeypatch):
    from pipeline.tabular import compiling

    for compile_seconds, expect in ((8.0, False), (0.0, True)):
        monkeypatch.setattr(compiling, "COMPILE_SECONDS", compile_seconds)
        engine = engine_on(room_mdp(), torch.zeros(25, 4), 2, steps_per_call=8, compile="auto")
        calls = []
        monkeypatch.setattr(engine, "compile_now", lambda calls=calls: calls.append(1) or 0.0)
        engine.run_call(10**6)
        assert bool(calls) == expect, compile_seconds


@pytest.mark.parametrize("planning", [1, 3])
def test_each_call_plans_planning_updates_per_step_and_agent(planning, monkeypatch):
    engine = engine_on(room_mdp(), torch.zeros(25, 4, dtype=torch.float64), 4, planning=planning, steps_per_call=5)
    shapes = []
    plan = engine._plan

    def counted(*args):  # (table, visits, *the model's tensors, up, live, recent)
        shapes.append(tuple(args[-3].shape))
        return plan(*args)

    monkeypatch.setattr(engine, "_plan", counted)
    engine.run_call()
    assert shapes == [(5, planning * 4)]  # T rounds of planning x B draws


def test_sweeps_are_value_iteration_on_the_learned_model():
    """On the deterministic room, once every pair has been tried the learned model is the true one, so enough
    sweeps leave every tried pair at Q* (the exact solver's), the untried at their initial value."""
    from pipeline.tabular.dp import maze_model, value_iteration

    mdp = room_mdp(slip=1.0, max_steps=200)
    table = torch.full((25, 4), 7.0)  # optimistic, above every Q*
    engine = engine_on(mdp, table, 8, eps_init=1.0, decay=1.0, sweeps=200, steps_per_call=64)
    for _ in range(20):
        engine.run_call()
    tried = engine.model.used.view(25, 4) > 0
    free = torch.tensor([6, 7, 8, 11, 12, 13, 16, 17])  # the room's cells but the exit
    assert tried[free].all()
    _, Q_star, _ = value_iteration(maze_model(MazeModel(ROOM), 1.0), 0.9, tol=1e-12)
    # the variants differ only in stepping back onto their own entrance (row 1): the engine's model saw a mix of
    # them, so compare the pairs that enter no entrance (rows 2-3 of the room, but row 2's UP)
    keep = torch.zeros(25, 4, dtype=torch.bool)
    keep[[11, 12, 13, 16, 17]] = True
    keep[[11, 12, 13], 0] = False
    assert torch.allclose(table[keep].double(), Q_star[0][keep], atol=1e-4)
    assert not torch.allclose(table[11, 0].double(), Q_star[0][11, 0], atol=1e-4)  # the mixed entrance reward
    assert (table[~tried] == 7.0).all()


def corridor(length: int) -> FiniteMDP:
    """States 0..length, start 0: "right" moves on (-1, +10 into the end), "stay" stays (-1); no slip."""
    S = length + 1
    idx = torch.arange(S)
    nxt = torch.stack([(idx + 1).clamp(max=length), idx], -1)[..., None]  # [S, 2, 1]
    reward = torch.full((S, 2, 1), -1.0, dtype=torch.float64)
    reward[length - 1, 0, 0] = 10.0
    done = torch.zeros(S, 2, 1, dtype=torch.bool)
    done[length - 1, 0, 0] = True
    one = torch.ones(S, 2, 1, dtype=torch.float64)
    return FiniteMDP(nxt, one, reward, done, done.clone(), torch.tensor([0]), torch.ones(1, dtype=torch.float64), 99)


@pytest.mark.parametrize("compile", ["off", "on"])
def test_backward_replay_carries_the_end_of_a_path_to_its_start_within_the_call(compile):
    # one agent walks the corridor to its end in one call (greedy "right", no learning in the loop: alpha 0); with
    # one planning update a step, the replay alone backs the path up last step first: Q(s, right) = 10 - (L-1-s)
    L = 12
    tables = {}
    for replay in (True, False):
        table = torch.tensor([[50.0, -100.0]]).repeat(L + 1, 1)  # optimistic: 50 above every value
        engine = engine_on(corridor(L), table, 1, alpha=0.0, gamma=1.0, planning=1, replay=replay)
        engine.steps_per_call, engine.compiled = L, False
        if compile == "on":
            engine._compile()
            engine.compile_now()
        assert engine.run_call()["step_count"].tolist() == [L]
        tables[replay] = table[:L, 0].clone()
    assert tables[True].tolist() == [10.0 - (L - 1 - s) for s in range(L)]
    # random draws among the tried pairs back up a pair from the values after it, mostly still at 50
    assert tables[False][0] > 10.0 - (L - 1) + 1
