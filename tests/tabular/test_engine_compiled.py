"""The fused engine's compile takes place (``compiled``, the loop run being the compiled one), so "compiled equals
eager" compares the two; and FrozenLake's outcome frequencies held to gymnasium's P without slack for the holes."""

import gymnasium as gym
import torch

from pipeline.envs.maze import MazeModel
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP
from tests.tabular.test_engine import engine_on, one_step


def test_a_compiled_engine_runs_compiled_and_matches_eager():
    # test_engine's own compiled-equals-eager maze and settings: inductor's cache serves the second compile
    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(9, seed=3)), 0.6, 400)
    runs = []
    for compile in ("off", "on"):
        table = torch.zeros(81, 4)
        engine = TabularEngine(mdp, table, num_envs=8, alpha=0.1, gamma=0.9, seed=5, steps_per_call=64, compile=compile)
        if compile == "on":
            engine.compile_now()
            assert engine.compiled, "the compile fell back to eager: nothing compiled would be compared"
            assert engine._call != engine._loop  # the call runs the compiled loop, not the eager one
        else:
            assert not engine.compiled and engine._call == engine._loop
        batches = [engine.run_call() for _ in range(10)]
        runs.append((table.clone(), torch.cat([b["episode_reward"] for b in batches]), engine.finished))
    (q0, r0, n0), (q1, r1, n1) = runs
    assert n0 > 5 and n0 == n1 and torch.equal(r0, r1)
    assert torch.allclose(q0, q1, atol=1e-6) and (q0 != 0).any()


def test_frozenlake_outcomes_match_gymnasiums_p_and_a_hole_restarts_at_the_start():
    """From state 6, LEFT: each of P's three outcomes (2, the hole 5, 10) a third of the time within 4 sd;
    the hole ends the episode, so that third is back at the start (0) and none is left standing on a hole."""
    n = 20000
    tol = lambda p: 4 * (p * (1 - p) / n) ** 0.5  # noqa: E731
    fl = FiniteMDP.from_gym("FrozenLake-v1")
    engine = engine_on(fl, torch.zeros(16, 4), n, alpha=0.0)
    _, pos, *_ = one_step(engine, [6] * n, [0] * n, torch.rand(n, generator=torch.Generator().manual_seed(2)))
    outcomes = gym.make("FrozenLake-v1").unwrapped.P[6][0]
    assert sorted(s2 for _, s2, _, _ in outcomes) == [2, 5, 10]
    for p, s2, _, done in outcomes:
        where = 0 if done else s2  # the hole: the episode ended and the agent restarted at FrozenLake's start
        assert abs((pos == where).float().mean().item() - p) < tol(p), (s2, (pos == where).float().mean().item())
    assert not ((pos == 5) | (pos == 7) | (pos == 11) | (pos == 12)).any()  # no agent left on a hole
    assert set(pos.unique().tolist()) == {0, 2, 10}
