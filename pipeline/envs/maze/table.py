"""The maze's one transition table, its constants and its one text renderer, in numpy (no torch, so that the
gymnasium envs, ``import pipeline``'s registration, stay cheap).

Cell types are the coursework report's: EMPTY 0, WALL 1, ENTRANCE 2, EXIT 3, TREASURE 4. Moves UP 0, DOWN 1,
LEFT 2, RIGHT 3. Rewards (its figure 1): -1 for a step onto a free cell, -5 for walking into a wall (no
movement), -5 for stepping back onto this episode's entrance, ``size**2`` at the exit, ``treasure_reward`` on a
treasure. :class:`~pipeline.envs.maze.MazeModel` (the TorchRL envs and the exact solvers) and
:class:`~pipeline.envs.maze.gymnasium_env.GymQMaze` both read :func:`transition_table`.
"""

from __future__ import annotations

import numpy as np

EMPTY, WALL, ENTRANCE, EXIT, TREASURE = 0, 1, 2, 3, 4
CHARS = {EMPTY: ".", WALL: "#", EXIT: "O", TREASURE: "T"}  # the entrance is drawn per episode ("I")
UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]])  # row, col offsets of UP, DOWN, LEFT, RIGHT
STEP_REWARD = -1.0
WALL_REWARD = ENTRANCE_REWARD = -5.0


def transition_table(layout: np.ndarray, treasure_reward: float = 0.0) -> dict[str, np.ndarray]:
    """For every cell ``s`` and move ``m``: ``next_state [S, 4]`` (a wall keeps the agent in place),
    ``reward [S, 4]`` (for an entrance elsewhere: the -5 onto this episode's entrance is the env's),
    ``hits_wall [S, 4]`` and ``terminal [S, 4]`` (the exit; wall cells, never occupied, are absorbing so that
    the exact solvers stay finite there)."""
    layout = np.asarray(layout)
    n = layout.shape[0]
    rows, cols = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    target_r = np.clip(rows.reshape(-1, 1) + MOVES[:, 0], 0, n - 1)
    target_c = np.clip(cols.reshape(-1, 1) + MOVES[:, 1], 0, n - 1)
    target = target_r * n + target_c
    flat = layout.reshape(-1)
    hits_wall = flat[target] == WALL
    here = np.broadcast_to(np.arange(n * n)[:, None], target.shape)
    next_state = np.where(hits_wall, here, target)
    cell = flat[next_state]
    reward = np.full(target.shape, STEP_REWARD)
    reward[cell == TREASURE] = treasure_reward
    reward[cell == EXIT] = float(n * n)
    reward[hits_wall] = WALL_REWARD
    exit_state = int(np.flatnonzero(flat == EXIT)[0])
    terminal = (next_state == exit_state) | (flat == WALL)[:, None]
    return {"next_state": next_state, "reward": reward, "hits_wall": hits_wall, "terminal": terminal}


def move_prob_of(move_prob: float | None, slip: float | None, default: float) -> float:
    """The probability of the intended move, given as ``move_prob`` or by the coursework report's word ``slip``
    (the same number: "a 0.6 chance of moving to the cell it intends to"); ``default`` when neither is."""
    if move_prob is not None and slip is not None and float(move_prob) != float(slip):
        raise ValueError(f"give move_prob or slip (the same number), not both: {move_prob} and {slip}")
    value = move_prob if move_prob is not None else slip
    return default if value is None else float(value)


def render_text(layout, marks=()) -> str:
    """The toy-text view: ``#`` wall, ``.`` empty, ``O`` exit, ``T`` treasure, then each ``(cells, char)`` of
    ``marks`` in order (flat indices; e.g. ``I`` this episode's entrance, ``A`` the agent, ``*`` a path)."""
    rows = np.asarray(layout).tolist()
    n = len(rows)
    grid = [[CHARS.get(v, ".") for v in row] for row in rows]
    for cells, char in marks:
        for s in cells:
            grid[int(s) // n][int(s) % n] = char
    return "\n".join("".join(row) for row in grid)
