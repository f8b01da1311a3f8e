"""Maze layouts: randomized Prim's algorithm on a square grid, text load/save, solvability.

Cell types are the coursework report's: EMPTY 0, WALL 1, ENTRANCE 2, EXIT 3, TREASURE 4. A layout stores
walls, empty cells, the exit and treasures; the entrance is drawn at every reset from the
free cells of the second row (``entrance_candidates``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from pipeline.envs.maze.table import CHARS, EMPTY, ENTRANCE, EXIT, TREASURE, WALL, render_text  # noqa: F401
from pipeline.run.errors import ConfigError

MIN_SIZE = 5


def _check_size(size) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise ConfigError(f"maze size must be an integer, got {size!r}")
    if size < MIN_SIZE:
        raise ConfigError(
            f"maze size must be >= {MIN_SIZE} (smaller grids have no room for an entrance and an exit), got {size}"
        )
    return int(size)


def prim_maze(size: int, seed: int = 0, treasures: int = 0) -> torch.Tensor:
    """A solvable ``size x size`` maze by randomized Prim's algorithm.

    Passages are carved between cells at odd coordinates inside the bounding walls, from a
    random start cell; an even ``size`` leaves an odd gap at the right and bottom, filled as
    walls. The exit is the rightmost free cell of the bottom-most free row.

    Args:
        size: side length including the bounding walls (>= 5).
        seed: generator seed (same seed, same maze).
        treasures: number of TREASURE cells placed on random empty cells (0 by default).

    Returns:
        ``[size, size]`` int64 cell types.
    """
    size = _check_size(size)
    rng = np.random.default_rng(seed)
    grid = np.ones((size, size), dtype=np.int64)
    rooms = (size - 1) // 2  # room cells at 1, 3, ..., 2 * rooms - 1 per axis
    in_maze = np.zeros((rooms, rooms), dtype=bool)
    start = (int(rng.integers(rooms)), int(rng.integers(rooms)))
    in_maze[start] = True
    grid[2 * start[0] + 1, 2 * start[1] + 1] = EMPTY
    frontier, in_frontier = [], np.zeros_like(in_maze)
    steps = ((-1, 0), (1, 0), (0, -1), (0, 1))

    def add_frontier(r, c):
        for dr, dc in steps:
            nr, nc = r + dr, c + dc
            if 0 <= nr < rooms and 0 <= nc < rooms and not in_maze[nr, nc] and not in_frontier[nr, nc]:
                in_frontier[nr, nc] = True
                frontier.append((nr, nc))

    add_frontier(*start)
    while frontier:
        i = int(rng.integers(len(frontier)))
        frontier[i], frontier[-1] = frontier[-1], frontier[i]
        r, c = frontier.pop()
        links = [
            (r + dr, c + dc)
            for dr, dc in steps
            if 0 <= r + dr < rooms and 0 <= c + dc < rooms and in_maze[r + dr, c + dc]
        ]
        pr, pc = links[int(rng.integers(len(links)))]
        grid[2 * r + 1, 2 * c + 1] = EMPTY
        grid[r + pr + 1, c + pc + 1] = EMPTY  # the wall between the two rooms
        in_maze[r, c] = True
        add_frontier(r, c)
    layout = torch.from_numpy(grid)
    exit_rc = _exit_cell(layout)
    layout[exit_rc] = EXIT
    if treasures:
        free = [tuple(x) for x in (layout == EMPTY).nonzero().tolist() if x[0] != 1]
        picks = rng.choice(len(free), size=min(treasures, len(free)), replace=False)
        for k in picks:
            layout[free[k]] = TREASURE
    return layout


def _exit_cell(grid: torch.Tensor) -> tuple[int, int]:
    free = grid != WALL
    rows = free.any(1).nonzero().flatten()
    if rows.numel() == 0:
        raise ConfigError("layout has no free cell")
    row = int(rows[-1])
    col = int(free[row].nonzero().flatten()[-1])
    return row, col


def manhattan_to_exit(grid: torch.Tensor) -> torch.Tensor:
    """Every cell's Manhattan distance to the exit, ``[size * size]`` in the states' (row-major) order: no path from
    a cell is shorter, whatever the walls (A*'s admissible heuristic on the grid).

    >>> manhattan_to_exit(prim_maze(5, seed=0)).view(5, 5)[1].tolist()  # the exit is at row 3, column 3
    [5, 4, 3, 2, 3]
    """
    (er, ec), size = (grid == EXIT).nonzero()[0].tolist(), grid.shape[0]
    r, c = torch.meshgrid(torch.arange(size), torch.arange(grid.shape[1]), indexing="ij")
    return ((r - er).abs() + (c - ec).abs()).reshape(-1)


def manhattan_bound(grid: torch.Tensor, top: float) -> torch.Tensor:
    """``top - max(d - 1, 0)`` per cell, ``d`` its :func:`manhattan_to_exit`: with ``top`` the exit's reward and
    every step costing at least 1, no policy's value from the cell is above it (an optimistic, admissible start)."""
    return top - (manhattan_to_exit(grid).to(torch.get_default_dtype()) - 1).clamp(min=0)


def entrance_candidates(grid: torch.Tensor) -> torch.Tensor:
    """Flat indices of the free cells of the second row (where an episode may start)."""
    size = grid.shape[1]
    cols = ((grid[1] == EMPTY) | (grid[1] == TREASURE)).nonzero().flatten()
    return 1 * size + cols


def reachable(grid: torch.Tensor, start: int) -> torch.Tensor:
    """Boolean ``[size * size]``: cells reachable from flat index ``start`` (4-neighbours): the connected
    component of free cells that holds it (``scipy.ndimage.label``)."""
    from scipy import ndimage

    labels, _ = ndimage.label((grid != WALL).numpy())  # 4-connectivity by default
    flat = torch.from_numpy(labels.reshape(-1))
    return (flat == flat[start]) & (flat > 0)


def validate_layout(grid: torch.Tensor) -> torch.Tensor:
    """Check a layout: square, bounded by walls, one exit, entrances in row 2, exit reachable."""
    if grid.ndim != 2 or grid.shape[0] != grid.shape[1]:
        raise ConfigError(f"layout must be square, got shape {tuple(grid.shape)}")
    _check_size(grid.shape[0])
    bad = set(grid.unique().tolist()) - {EMPTY, WALL, EXIT, TREASURE}
    if bad:
        raise ConfigError(f"layout cell types must be in {{0, 1, 3, 4}}, got {sorted(bad)}")
    border = torch.cat([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
    if (border != WALL).any():
        raise ConfigError("layout must be bounded by walls")
    if int((grid == EXIT).sum()) != 1:
        raise ConfigError(f"layout must have exactly one exit, got {int((grid == EXIT).sum())}")
    starts = entrance_candidates(grid)
    if starts.numel() == 0:
        raise ConfigError("layout has no free cell in its second row for an entrance")
    exit_index = int((grid.flatten() == EXIT).nonzero())
    joined = reachable(grid, exit_index)  # one labelling: the entrances must lie in the exit's component
    for s in starts.tolist():
        if not joined[s]:
            raise ConfigError(f"layout has no reachable exit from entrance cell {divmod(s, grid.shape[1])}")
    return grid


def layout_to_text(grid: torch.Tensor) -> list[str]:
    """One string per row: ``#`` wall, ``.`` empty, ``O`` exit, ``T`` treasure."""
    return render_text(grid.numpy()).split("\n")


def layout_from_text(lines: list[str] | str) -> torch.Tensor:
    """The inverse of :func:`layout_to_text` (also accepts one newline-separated string); validated."""
    if isinstance(lines, str):
        lines = [line for line in lines.splitlines() if line.strip()]
    codes = {ch: v for v, ch in CHARS.items()}
    rows = []
    for i, line in enumerate(lines):
        unknown = set(line) - set(codes)
        if unknown:
            raise ConfigError(f"layout line {i} has unknown characters {sorted(unknown)}; allowed: # . O T")
        rows.append([codes[ch] for ch in line])
    if len({len(r) for r in rows}) != 1:
        raise ConfigError("layout lines must all have the same length")
    return validate_layout(torch.tensor(rows, dtype=torch.int64))


def save_layout(grid: torch.Tensor, path: str | Path) -> None:
    from pipeline.run.rundir import write_text

    write_text(path, "\n".join(layout_to_text(grid)) + "\n")


def load_layout(path: str | Path) -> torch.Tensor:
    return layout_from_text(Path(path).read_text())
