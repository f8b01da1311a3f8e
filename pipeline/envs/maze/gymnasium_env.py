"""The coursework report's Maze and slippery QMaze as plain ``gymnasium.Env`` classes.

For Stable-Baselines3, CleanRL and other gymnasium users; the TorchRL envs are
:class:`~pipeline.envs.maze.MazeEnv` and :class:`~pipeline.envs.maze.QMazeEnv`, with the same
dynamics (both read :func:`~pipeline.envs.maze.table.transition_table`; ``tests/envs/test_gym_maze.py``
checks that they agree). This module imports neither torchrl nor matplotlib at module level, so that
``import pipeline`` (which calls :func:`register_envs`) stays cheap.

Registered ids (``import pipeline`` registers them)::

    import gymnasium, pipeline
    env = gymnasium.make("pipeline/QMaze-v0", size=15)   # GymQMaze
    env = gymnasium.make("pipeline/Maze-v0", size=15)    # GymMaze
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pipeline.envs.maze.layout import entrance_candidates, prim_maze, validate_layout
from pipeline.envs.maze.table import ENTRANCE, ENTRANCE_REWARD, EXIT, WALL, move_prob_of, render_text, transition_table
from pipeline.run.errors import ConfigError

RENDER_MODES = ("ansi", "rgb_array")
QMAZE_ID, MAZE_ID = "pipeline/QMaze-v0", "pipeline/Maze-v0"


class GymQMaze(gym.Env):
    """The slippery QMaze: a Prim's maze walked by a state index.

    ## Description
    The agent starts at an entrance, drawn uniformly at every reset from the free cells of the
    maze's second row, and must reach the exit (the rightmost free cell of the bottom-most free
    row). The layout is ``prim_maze(size, maze_seed)`` (:mod:`pipeline.envs.maze.layout`), fixed
    for the env's lifetime. The floor is slippery: the agent moves as intended with probability
    ``move_prob`` (the coursework report's "slip"), otherwise in one of the three other directions, uniformly.

    ## Action Space
    ``Discrete(4)``: 0 UP, 1 DOWN, 2 LEFT, 3 RIGHT.

    ## Observation Space
    ``Discrete(size * size)``: the agent's cell ``row * size + col``.

    ## Rewards
    For the move actually made: -1 for a step onto a free cell; -5 for walking into a wall (the
    agent stays in place); -5 for stepping back onto this episode's entrance; ``size**2`` for
    reaching the exit. The same as :class:`~pipeline.envs.maze.MazeModel`.

    ## Starting State
    This episode's entrance, drawn with ``self.np_random`` (seed it with ``reset(seed=...)``).

    ## Episode End
    Terminated when the agent reaches the exit. Truncated after ``max_steps`` steps
    (``10 * size**2`` by default); the env truncates itself, so the registered ids carry no
    ``max_episode_steps`` (``env.spec.max_episode_steps`` is None).

    ## Information
    ``step`` returns ``info = {"move": m, "slipped": bool}``, ``m`` the move actually made;
    ``reset`` returns ``info = {"entrance": e}``.

    ## Arguments
    ``size`` (15): maze side length, walls included (>= 5). ``move_prob`` (0.6; ``slip`` is accepted as its
    name): probability of the intended move. ``maze_seed`` (0): seed of the Prim layout. ``max_steps`` (None:
    ``10 * size**2``): truncation horizon. ``render_mode``: None, ``"ansi"`` (the text grid as a
    string: ``#`` wall, ``.`` empty, ``I`` entrance, ``O`` exit, ``A`` agent) or ``"rgb_array"``
    (an ``H x W x 3`` uint8 image of :func:`~pipeline.envs.maze.render.draw_maze`).

    The agent's cell is ``self.state`` and this episode's entrance ``self.entrance``; tests may
    set ``self.state`` to place the agent.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 4}
    default_move_prob = 0.6

    def __init__(
        self,
        size: int = 15,
        move_prob: float | None = None,
        maze_seed: int = 0,
        max_steps: int | None = None,
        render_mode: str | None = None,
        slip: float | None = None,
    ):
        move_prob = move_prob_of(move_prob, slip, self.default_move_prob)
        if not 0.0 <= move_prob <= 1.0:
            raise ConfigError(f"move_prob (probability of the intended move) must be in [0, 1], got {move_prob}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode must be None or one of {list(RENDER_MODES)}, got {render_mode!r}")
        layout = validate_layout(prim_maze(size, seed=maze_seed))  # checks size, raises ConfigError
        self.size = int(size)
        if max_steps is None:
            max_steps = 10 * self.size**2
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ConfigError(f"max_steps must be an integer >= 1 or None, got {max_steps!r}")
        self.move_prob, self.maze_seed, self.max_steps = move_prob, int(maze_seed), int(max_steps)
        self.render_mode = render_mode
        self.layout = layout.numpy().astype(np.int64)
        self.num_states = self.size * self.size
        table = transition_table(self.layout)
        self.next_state, self.reward, self.hits_wall = table["next_state"], table["reward"], table["hits_wall"]
        self.exit_state = int(np.flatnonzero(self.layout.reshape(-1) == EXIT)[0])
        self.entrances = entrance_candidates(layout).numpy()  # as MazeModel.entrances
        self._padded = np.pad(self.layout, 1, constant_values=WALL)
        self.action_space = spaces.Discrete(4)
        self.observation_space = self._make_observation_space()
        self.state = self.entrance = int(self.entrances[0])
        self.steps = 0

    # observations ---------------------------------------------------------------------
    def _make_observation_space(self) -> spaces.Space:
        return spaces.Discrete(self.num_states)

    def _observe(self):
        return int(self.state)

    # reset / step --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.entrance = int(self.entrances[self.np_random.integers(len(self.entrances))])
        self.state = self.entrance
        self.steps = 0
        return self._observe(), {"entrance": self.entrance}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in {self.action_space} (0 UP, 1 DOWN, 2 LEFT, 3 RIGHT), got {action!r}")
        action = int(action)
        move, slipped = action, False
        if self.move_prob < 1.0 and self.np_random.random() >= self.move_prob:
            move, slipped = (action + int(self.np_random.integers(1, 4))) % 4, True
        s = self.state
        nxt = int(self.next_state[s, move])
        wall = bool(self.hits_wall[s, move])
        reward = ENTRANCE_REWARD if nxt == self.entrance and not wall else float(self.reward[s, move])
        self.state = nxt
        self.steps += 1
        terminated = nxt == self.exit_state
        truncated = self.steps >= self.max_steps and not terminated
        return self._observe(), float(reward), terminated, truncated, {"move": move, "slipped": slipped}

    # rendering -----------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                f"{type(self).__name__}.render() called without a render_mode; pass "
                f"render_mode='ansi' or 'rgb_array' to gymnasium.make"
            )
            return None
        if self.render_mode == "ansi":
            return self._render_text()
        return self._render_rgb()

    def _render_text(self) -> str:
        return render_text(self.layout, (([self.entrance], "I"), ([self.state], "A")))

    def _render_rgb(self) -> np.ndarray:
        # An Agg figure of its own (not pyplot's): no GUI window whatever the backend, nothing left open.
        import torch
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from pipeline.envs.maze.render import draw_maze

        fig = Figure(figsize=(min(12, 2 + self.size * 0.18),) * 2)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        draw_maze(torch.from_numpy(self.layout), ax, entrances=torch.tensor([self.entrance]))
        r, c = divmod(self.state, self.size)
        ax.scatter([c], [r], marker="o", s=60, color="tab:blue", edgecolor="k", zorder=4)
        fig.canvas.draw()
        image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]  # Agg canvas
        fig.clear()
        return image


class GymMaze(GymQMaze):
    """The coursework report's deterministic Maze, observed locally.

    ## Description
    :class:`GymQMaze`'s maze, rewards and episode end, with ``move_prob=1.0`` by default (the agent
    always moves as intended).

    ## Action Space
    ``Discrete(4)``: 0 UP, 1 DOWN, 2 LEFT, 3 RIGHT.

    ## Observation Space
    ``Dict`` as :class:`~pipeline.envs.maze.MazeEnv` observes:
    ``dist_to_exit``: int64 ``Box(-(size-1), size-1, (2,))``, exit row/col minus agent row/col;
    ``neighbours``: int64 ``Box(0, 4, (3, 3))``, the cell types around the agent (0 empty,
    1 wall, 2 this episode's entrance, 3 exit).

    ## Rewards
    -1 per step, -5 for a wall (no movement), -5 for stepping back onto this episode's entrance,
    ``size**2`` at the exit.

    ## Episode End
    Terminated at the exit; truncated after ``max_steps`` (``10 * size**2`` by default).

    ## Arguments
    As :class:`GymQMaze`, with ``move_prob=1.0`` by default.
    """

    default_move_prob = 1.0

    def _make_observation_space(self) -> spaces.Space:
        far = self.size - 1
        return spaces.Dict(
            {
                "dist_to_exit": spaces.Box(-far, far, shape=(2,), dtype=np.int64),
                "neighbours": spaces.Box(0, 4, shape=(3, 3), dtype=np.int64),
            }
        )

    def _observe(self) -> dict:
        r, c = divmod(self.state, self.size)
        er, ec = divmod(self.exit_state, self.size)
        around = self._padded[r : r + 3, c : c + 3].copy()  # padded by one: rows r-1..r+1 of the layout
        ent_r, ent_c = divmod(self.entrance, self.size)
        if abs(ent_r - r) <= 1 and abs(ent_c - c) <= 1:
            around[ent_r - r + 1, ent_c - c + 1] = ENTRANCE
        return {"dist_to_exit": np.array([er - r, ec - c], dtype=np.int64), "neighbours": around}


def register_envs() -> None:
    """Register ``pipeline/QMaze-v0`` (:class:`GymQMaze`) and ``pipeline/Maze-v0`` (:class:`GymMaze`)
    with gymnasium; idempotent. ``import pipeline`` calls it."""
    for env_id, cls in ((QMAZE_ID, "GymQMaze"), (MAZE_ID, "GymMaze")):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"pipeline.envs.maze.gymnasium_env:{cls}")
