"""Image rendering of a maze: layout, optional agent path, greedy-policy arrows, value heatmap."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import torch

from pipeline.envs.maze.layout import EXIT, TREASURE, WALL

ARROWS = {0: (0, 1), 1: (0, -1), 2: (-1, 0), 3: (1, 0)}  # UP, DOWN, LEFT, RIGHT in plot coordinates


def draw_maze(
    layout: torch.Tensor,
    ax=None,
    *,
    values: torch.Tensor | None = None,
    policy: torch.Tensor | None = None,
    path: list[int] | None = None,
    entrances: torch.Tensor | None = None,
    title: str = "",
    value_range: tuple[float, float] | None = None,
    value_label: str = "value",
):
    """Draw a maze on ``ax`` (a new figure if None) and return the figure.

    Args:
        values: ``[S]`` state values shown as a heatmap over free cells.
        policy: ``[S]`` greedy actions drawn as arrows.
        path: visited state indices, drawn as a line.
        entrances: state indices of the possible entrances, marked.
        value_range: ``(vmin, vmax)`` of the heatmap's colours (two maps drawn on one scale compare).
        value_label: the colour bar's label.
    """
    grid = layout.numpy()
    n = grid.shape[0]
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(min(12, 2 + n * 0.18),) * 2)
    base = np.where(grid == WALL, 0.15, 1.0)
    ax.imshow(base, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    free = grid != WALL
    if values is not None:
        v = values.reshape(n, n).numpy().astype(float)
        shown = np.ma.masked_where(~free, v)
        vmin, vmax = value_range if value_range is not None else (None, None)
        im = ax.imshow(shown, cmap="viridis", interpolation="nearest", vmin=vmin, vmax=vmax)
        plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label=value_label)
    if policy is not None and n <= 60:
        act = policy.reshape(n, n).numpy()
        ys, xs = np.nonzero(free & (grid != EXIT))
        u = np.array([ARROWS[int(a)][0] for a in act[ys, xs]])
        w = np.array([ARROWS[int(a)][1] for a in act[ys, xs]])
        ax.quiver(xs, ys, u, w, color="tab:red", scale=n * 1.4, width=0.003)
    if path:
        p = np.array(path)
        ax.plot(p % n, p // n, color="tab:orange", lw=1.5)
    ey, ex = np.nonzero(grid == EXIT)
    ax.scatter(ex, ey, marker="*", s=120, color="gold", edgecolor="k", zorder=3, label="exit")
    ty, tx = np.nonzero(grid == TREASURE)
    if len(tx):
        ax.scatter(tx, ty, marker="D", s=30, color="tab:purple", zorder=3, label="treasure")
    if entrances is not None:
        e = entrances.numpy()
        ax.scatter(e % n, e // n, marker="v", s=25, color="tab:green", zorder=3, label="entrances")
    if path:
        ax.lines[-1].set_label("greedy episode")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=4, fontsize=8, frameon=False)
    ax.set_xticks([]), ax.set_yticks([])
    ax.set_title(title)
    return fig if fig is not None else ax.figure
