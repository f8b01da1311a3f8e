import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from pipeline.envs.maze import DOWN, LEFT, RIGHT, UP, MazeEnv, QMazeEnv
from pipeline.envs.maze.layout import (
    EMPTY,
    EXIT,
    TREASURE,
    WALL,
    entrance_candidates,
    layout_from_text,
    layout_to_text,
    load_layout,
    prim_maze,
    reachable,
    save_layout,
)
from pipeline.envs.maze.render import draw_maze
from pipeline.run.errors import ConfigError

TINY = ["#####", "#...#", "###.#", "###O#", "#####"]
ROOM = ["#######", "#.....#", "#.....#", "#.....#", "#.....#", "#....O#", "#######"]


@pytest.mark.parametrize("size", [5, 6, 7, 10, 15, 40])
@pytest.mark.parametrize("seed", range(8))
def test_prim_mazes_are_solvable(size, seed):
    grid = prim_maze(size, seed)
    assert grid.shape == (size, size)
    assert (grid[0] == WALL).all() and (grid[-1] == WALL).all() and (grid[:, 0] == WALL).all()
    free = (grid != WALL).flatten()
    start = int(entrance_candidates(grid)[0])
    seen = reachable(grid, start)
    assert torch.equal(seen, free), "every free cell is reachable"
    exit_rc = (grid == EXIT).nonzero()[0].tolist()
    last_free_row = int((grid != WALL).any(1).nonzero().max())
    assert exit_rc[0] == last_free_row and exit_rc[1] == int((grid[last_free_row] != WALL).nonzero().max())


def test_same_seed_same_maze_and_a_big_maze_is_solvable():
    assert torch.equal(prim_maze(21, 3), prim_maze(21, 3))
    assert not torch.equal(prim_maze(21, 3), prim_maze(21, 4))
    big = prim_maze(301, 0)  # the coursework report generates up to size 500; its speed is a benchmark, not a test
    assert big.shape == (301, 301) and bool((big == 3).any())


def test_treasure_optional():
    assert not (prim_maze(15, 0) == TREASURE).any()
    assert int((prim_maze(15, 0, treasures=3) == TREASURE).sum()) == 3


@pytest.mark.parametrize("bad,match", [(4, ">= 5"), (2.5, "integer"), ("9", "integer"), (True, "integer")])
def test_bad_sizes_refused(bad, match):
    with pytest.raises(ConfigError, match=match):
        prim_maze(bad)


def test_text_roundtrip_and_refusals(tmp_path):
    grid = prim_maze(13, 1, treasures=2)
    save_layout(grid, tmp_path / "layout.txt")
    assert torch.equal(load_layout(tmp_path / "layout.txt"), grid)
    assert layout_to_text(layout_from_text(TINY)) == TINY
    blocked = ["#####", "#...#", "#####", "###O#", "#####"]
    with pytest.raises(ConfigError, match="no reachable exit"):
        layout_from_text(blocked)
    with pytest.raises(ConfigError, match="unknown characters"):
        layout_from_text(["#####", "#.x.#", "###.#", "###O#", "#####"])


@pytest.mark.parametrize("cls", [MazeEnv, QMazeEnv])
@pytest.mark.parametrize("batch", [0, 6])
def test_specs_shapes_and_seeding(cls, batch):
    grid = prim_maze(11, 0)
    env = cls(grid, batch, seed=0)
    check_env_specs(env)
    td = env.rollout(20, break_when_any_done=False)
    assert td.shape == ((batch, 20) if batch else (20,))
    torch.manual_seed(0)
    a = cls(grid, batch, seed=5).rollout(30, break_when_any_done=False)
    torch.manual_seed(0)
    b = cls(grid, batch, seed=5).rollout(30, break_when_any_done=False)
    assert torch.equal(a["next", "reward"], b["next", "reward"])
    if cls is MazeEnv:
        assert td["neighbours"].shape[-2:] == (3, 3) and td["dist_to_exit"].shape[-1] == 2


def _place(env, row, col, entrance_col=1):
    size = env.size
    env.reset()
    env._pos[:] = row * size + col
    env._entrance[:] = 1 * size + entrance_col


def _step(env, action):
    from tensordict import TensorDict

    out = env._step(TensorDict(action=torch.tensor(action), batch_size=[]))
    return float(out["reward"]), bool(out["terminated"])


def test_reward_table_of_the_seed():
    env = MazeEnv(layout_from_text(TINY), 0, seed=0)
    _place(env, 1, 2, entrance_col=1)
    assert _step(env, UP) == (-5.0, False) and int(env._pos) == 1 * 5 + 2  # wall: no move
    assert _step(env, LEFT) == (-5.0, False)  # back onto the entrance
    assert _step(env, RIGHT) == (-1.0, False)  # onto (1,2), empty
    assert _step(env, RIGHT) == (-1.0, False)  # onto (1,3)
    assert _step(env, DOWN) == (-1.0, False)
    assert _step(env, DOWN) == (25.0, True)  # the exit: size**2, terminates


def test_observations_of_the_maze():
    env = MazeEnv(layout_from_text(TINY), 0, seed=0)
    _place(env, 1, 1, entrance_col=1)
    obs = env._observe()
    assert obs["dist_to_exit"].tolist() == [2, 2]
    assert obs["neighbours"].tolist() == [[WALL, WALL, WALL], [WALL, 2, EMPTY], [WALL, WALL, WALL]]
    text = env.render_text()
    assert text.splitlines()[1] == "#A..#" and "O" in text


def test_slip_probability_within_binomial_tolerance():
    n = 40000
    env = QMazeEnv(layout_from_text(ROOM), n, move_prob=0.6, seed=1)
    _place(env, 3, 3, entrance_col=1)
    from tensordict import TensorDict

    env._step(TensorDict(action=torch.full((n,), UP), batch_size=[n]))
    moved = env._pos - (3 * 7 + 3)
    counts = {d: (moved == d).float().mean().item() for d in (-7, 7, -1, 1)}
    tol = lambda p: 4 * math.sqrt(p * (1 - p) / n)  # noqa: E731
    assert abs(counts[-7] - 0.6) < tol(0.6)
    for d in (7, -1, 1):
        assert abs(counts[d] - 0.4 / 3) < tol(0.4 / 3)


def test_rendering_png(tmp_path):
    grid = prim_maze(15, 0)
    fig = draw_maze(
        grid,
        values=torch.randn(225),
        policy=torch.randint(4, (225,)),
        path=[16, 17, 18],
        entrances=entrance_candidates(grid),
    )
    from pipeline.run.rundir import save_figure

    save_figure(fig, tmp_path / "m.png")
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"
