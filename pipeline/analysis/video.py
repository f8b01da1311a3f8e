"""Watch the agent: greedy episodes rendered to an animated GIF.

A gymnasium env is played through TorchRL's ``GymEnv(from_pixels=True, pixels_only=False)``, which renders every
step (``render_mode="rgb_array"``, no window) into ``pixels`` beside the observation the policy reads; the maze is
drawn from its own layout, one picture per visited cell. Frames are written with Pillow (matplotlib's own
dependency), one GIF frame per env frame: an episode of ``T`` steps gives ``T + 1`` frames.

    >>> import numpy as np
    >>> frames = maze_frames(torch.tensor([[1, 1, 1], [1, 0, 3], [1, 1, 1]]), [4, 5], cell=2)
    >>> frames.shape, frames.dtype
    ((2, 6, 6, 3), dtype('uint8'))
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from PIL import Image
from torchrl.envs import DoubleToFloat, GymEnv, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from pipeline.envs import time_limit
from pipeline.envs.maze.layout import EXIT, WALL

COLOURS = {"wall": (40, 40, 40), "free": (250, 250, 250), "exit": (240, 190, 0), "trail": (255, 190, 120)}
AGENT = (200, 30, 30)


def play_frames(env_id: str, policy, seed: int, device=None, max_steps: int | None = None) -> np.ndarray:
    """One greedy episode of ``policy`` on ``env_id`` from ``seed``: its frames ``[T + 1, H, W, 3]`` (uint8); with
    ``max_steps``, its first ``max_steps`` steps at most (default: the env's time limit)."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # pygame draws off-screen: no display is needed or opened
    base = GymEnv(env_id, from_pixels=True, pixels_only=False, categorical_action_encoding=True, device=device)
    env = TransformedEnv(base, DoubleToFloat())
    try:
        env.set_seed(seed)
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            limit = max_steps if max_steps is not None else time_limit(env_id) or 1000
            td = env.rollout(limit, policy, break_when_any_done=True)
        frames = torch.cat([td["pixels"][:1], td["next", "pixels"]])
    finally:
        env.close()
    return frames.cpu().numpy().astype(np.uint8)


def maze_frames(layout: torch.Tensor, path: list[int], cell: int = 6) -> np.ndarray:
    """The maze with the agent at each state of ``path`` (its trail behind it): ``[len(path), H, W, 3]``."""
    grid = layout.numpy()
    n = grid.shape[0]
    base = np.empty((n, n, 3), dtype=np.uint8)
    base[:] = COLOURS["free"]
    base[grid == WALL] = COLOURS["wall"]
    base[grid == EXIT] = COLOURS["exit"]
    frames = []
    trail = base.copy()
    for s in path:
        r, c = divmod(int(s), n)
        frame = trail.copy()
        frame[r, c] = AGENT
        frames.append(frame)
        if grid[r, c] != EXIT:
            trail[r, c] = COLOURS["trail"]
    out = np.stack(frames)
    return out.repeat(cell, axis=1).repeat(cell, axis=2)


def write_gif(frames: np.ndarray, path: str | Path, fps: int = 50, width: int = 300) -> int:
    """Write ``frames`` ``[N, H, W, 3]`` as a looping GIF at most ``width`` pixels wide; returns ``N``."""
    h, w = frames.shape[1:3]
    size = (min(w, width), max(1, round(h * min(w, width) / w)))
    images = [Image.fromarray(f).resize(size, Image.Resampling.NEAREST) for f in frames]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=max(20, 1000 // fps), loop=0)
    return len(images)


def record_episodes(env_id: str, policy, path: str | Path, episodes: int, seed: int, device=None) -> list[int]:
    """``episodes`` greedy episodes from seeds ``seed, seed + 1, ...`` one after another in one GIF at ``path``;
    returns each episode's steps."""
    clips = [play_frames(env_id, policy, seed + k, device) for k in range(episodes)]
    write_gif(np.concatenate(clips), path)
    return [len(c) - 1 for c in clips]
