"""The coursework report's Maze and its slippery QMaze as batched TorchRL envs.

Description:
    An agent walks a Prim's maze (:mod:`pipeline.envs.maze.layout`) from an entrance in the
    second row to the exit. All ``B`` copies share one layout; each has its own agent and
    entrance, drawn again at every reset.

Action Space:
    ``Categorical(4)``: UP 0, DOWN 1, LEFT 2, RIGHT 3.

Observation Space:
    ``MazeEnv``: ``dist_to_exit`` (int64 ``[2]``, exit row/col minus agent row/col) and
    ``neighbours`` (int64 ``[3, 3]`` cell types around the agent, this episode's entrance as 2).
    ``QMazeEnv``: ``observation``, the state index ``row * size + col`` (int64).

Reward (the coursework report's figure 1):
    -1 for a step onto an empty cell, -5 for walking into a wall (no movement), -5 for
    stepping back onto this episode's entrance, ``size**2`` for reaching the exit,
    ``treasure_reward`` for a treasure cell.

Episode End:
    Terminated at the exit. Optional truncation after ``max_steps`` (off by default, as in
    the coursework report).

Arguments:
    ``move_prob``: probability of the intended move (QMaze 0.6, the coursework report's "slip"; ``slip=``
    is accepted as its name); otherwise one of the three other moves, uniformly, with that cell's reward.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pipeline.envs.maze.layout import entrance_candidates, validate_layout
from pipeline.envs.maze.table import (  # noqa: F401 (the moves and rewards, re-exported)
    DOWN,
    ENTRANCE,
    ENTRANCE_REWARD,
    EXIT,
    LEFT,
    RIGHT,
    STEP_REWARD,
    UP,
    WALL,
    WALL_REWARD,
    move_prob_of,
    render_text,
    transition_table,
)
from pipeline.envs.specs import done_spec
from pipeline.run.errors import ConfigError

MOVES = torch.tensor([[-1, 0], [1, 0], [0, -1], [0, 1]])


class MazeModel:
    """The layout's transition table (:func:`~pipeline.envs.maze.table.transition_table`) as tensors: for every
    cell and move, the cell reached and the reward.

    ``next_state[s, m]`` (a wall keeps the agent in place), ``reward[s, m]`` for an entrance
    elsewhere; :meth:`rewards_for_entrance` adds the -5 for stepping onto entrance ``e``.
    """

    def __init__(self, layout: torch.Tensor, treasure_reward: float = 0.0):
        self.layout = validate_layout(layout.long())
        self.size = int(layout.shape[0])
        self.num_states = self.size * self.size
        table = transition_table(self.layout.numpy(), treasure_reward)
        self.hits_wall = torch.from_numpy(table["hits_wall"])
        self.next_state = torch.from_numpy(table["next_state"])
        self.reward = torch.from_numpy(table["reward"]).float()
        flat = self.layout.flatten()
        self.exit_state = int((flat == EXIT).nonzero())
        self.free = flat != WALL
        self.terminal = torch.from_numpy(table["terminal"])
        self.entrances = entrance_candidates(self.layout)

    def rewards_for_entrance(self, entrance: torch.Tensor) -> torch.Tensor:
        """``[..., S, 4]`` rewards when ``entrance`` (``[...]`` state indices) is this episode's."""
        onto = self.next_state == entrance[..., None, None]
        moved = ~self.hits_wall
        return torch.where(onto & moved, ENTRANCE_REWARD, self.reward)

    def move_probabilities(self, move_prob: float) -> torch.Tensor:
        """``[4, 4]``: P(actual move m | intended action a), ``move_prob`` on the diagonal."""
        probs = torch.full((4, 4), (1.0 - move_prob) / 3.0)
        probs.fill_diagonal_(move_prob)
        return probs


class MazeEnv(EnvBase):
    """The coursework report's Maze, batched (see the module docstring).

    Args:
        layout: ``[size, size]`` cell types (e.g. :func:`~pipeline.envs.maze.layout.prim_maze`).
        batch_size: number of agents ``B`` (0 for an unbatched env).
        move_prob: probability of the intended move (1.0: deterministic Maze; ``slip`` is its coursework name).
        max_steps: truncate episodes after this many steps (None: never, as in the coursework report).
        treasure_reward: reward of a treasure cell.
        seed: seed of the env's generator (entrances and slips).

    Examples:
        >>> from pipeline.envs.maze.layout import prim_maze
        >>> env = MazeEnv(prim_maze(9, seed=0), batch_size=4, seed=0)
        >>> env.rollout(3)["neighbours"].shape
        torch.Size([4, 3, 3, 3])
    """

    batch_locked = True
    default_move_prob = 1.0

    def __init__(
        self,
        layout: torch.Tensor,
        batch_size: int = 0,
        *,
        move_prob: float | None = None,
        slip: float | None = None,
        max_steps: int | None = None,
        treasure_reward: float = 0.0,
        seed: int | None = None,
        device=None,
    ):
        move_prob = move_prob_of(move_prob, slip, self.default_move_prob)
        if not 0.0 <= move_prob <= 1.0:
            raise ConfigError(f"move_prob (probability of the intended move) must be in [0, 1], got {move_prob}")
        if not isinstance(batch_size, int) or batch_size < 0:
            raise ConfigError(f"batch_size must be an integer >= 0 (0: unbatched), got {batch_size!r}")
        if max_steps is not None and max_steps < 1:
            raise ConfigError(f"max_steps must be >= 1 or None, got {max_steps}")
        shape = torch.Size([batch_size]) if batch_size else torch.Size([])
        super().__init__(device=device or "cpu", batch_size=shape)
        self.model = MazeModel(layout, treasure_reward)
        self.size, self.move_prob, self.max_steps = self.model.size, move_prob, max_steps
        self.num_envs = max(batch_size, 1)
        self._next_state = self.model.next_state.to(self.device)
        self._terminal = self.model.terminal.to(self.device)
        self._hits_wall = self.model.hits_wall.to(self.device)
        self._reward = self.model.reward.to(self.device)
        self._entrances = self.model.entrances.to(self.device)
        self._padded = torch.nn.functional.pad(self.model.layout, (1, 1, 1, 1), value=WALL).to(self.device)
        self._pos = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self._entrance = torch.zeros_like(self._pos)
        self._steps = torch.zeros_like(self._pos)
        self._make_spec()
        self.set_seed(int(torch.randint(0, 2**31 - 1, ()).item()) if seed is None else seed)

    # specs ---------------------------------------------------------------------------
    def _observation_spec(self, shape) -> Composite:
        n = self.size
        return Composite(
            dist_to_exit=Unbounded(shape=(*shape, 2), dtype=torch.int64, device=self.device),
            neighbours=Categorical(5, shape=(*shape, 3, 3), dtype=torch.int64, device=self.device),
            position=Categorical(n * n, shape=shape, dtype=torch.int64, device=self.device),
            shape=shape,
        )

    def _make_spec(self) -> None:
        shape = self.batch_size
        self.observation_spec = self._observation_spec(shape)
        self.action_spec = Categorical(4, shape=shape, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device)
        self.done_spec = done_spec(shape, self.device)

    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(int(seed) if seed is not None else 0)

    # observations ---------------------------------------------------------------------
    def _observe(self) -> dict:
        n = self.size
        r, c = self._pos // n, self._pos % n
        er, ec = divmod(self.model.exit_state, n)
        dist = torch.stack([er - r, ec - c], -1)
        offsets = torch.arange(-1, 2, device=self.device)
        rr = (r[:, None, None] + 1 + offsets[None, :, None]).expand(-1, 3, 3)
        cc = (c[:, None, None] + 1 + offsets[None, None, :]).expand(-1, 3, 3)
        around = self._padded[rr, cc]
        ent_r, ent_c = self._entrance // n, self._entrance % n
        is_entrance = (rr - 1 == ent_r[:, None, None]) & (cc - 1 == ent_c[:, None, None])
        around = torch.where(is_entrance, ENTRANCE, around)
        shape = self.batch_size
        return {
            "dist_to_exit": dist.reshape(*shape, 2),
            "neighbours": around.reshape(*shape, 3, 3),
            "position": self._pos.reshape(shape).clone(),
        }

    # reset / step --------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        mask = (
            torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
            if mask is None
            else mask.reshape(self.num_envs)
        )
        draw = torch.randint(len(self._entrances), (self.num_envs,), generator=self.rng, device=self.device)
        entrance = self._entrances[draw]
        self._entrance = torch.where(mask, entrance, self._entrance)
        self._pos = torch.where(mask, entrance, self._pos)
        self._steps = torch.where(mask, 0, self._steps)
        falses = torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)
        return TensorDict(
            **self._observe(),
            done=falses,
            terminated=falses.clone(),
            truncated=falses.clone(),
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_envs)
        move = action
        if self.move_prob < 1.0:
            slipped = torch.rand(self.num_envs, generator=self.rng, device=self.device) >= self.move_prob
            other = (action + torch.randint(1, 4, (self.num_envs,), generator=self.rng, device=self.device)) % 4
            move = torch.where(slipped, other, action)
        nxt = self._next_state[self._pos, move]
        reward = self._reward[self._pos, move]
        onto_entrance = (nxt == self._entrance) & ~self._hits_wall[self._pos, move]
        reward = torch.where(onto_entrance, ENTRANCE_REWARD, reward)
        terminated = self._terminal[self._pos, move]
        self._pos = nxt
        self._steps = self._steps + 1
        truncated = (self._steps >= self.max_steps) & ~terminated if self.max_steps else torch.zeros_like(terminated)
        shape = self.batch_size
        return TensorDict(
            **self._observe(),
            reward=reward.reshape(*shape, 1).float(),
            done=(terminated | truncated).reshape(*shape, 1),
            terminated=terminated.reshape(*shape, 1),
            truncated=truncated.reshape(*shape, 1),
            batch_size=shape,
            device=self.device,
        )

    # rendering -----------------------------------------------------------------------
    def render_text(self, index: int = 0) -> str:
        """The toy-text view of copy ``index``: ``#`` wall, ``.`` empty, ``I`` entrance, ``O`` exit,
        ``T`` treasure, ``A`` the agent. Returns the string; never prints."""
        marks = (([int(self._entrance[index])], "I"), ([int(self._pos[index])], "A"))
        return render_text(self.model.layout.numpy(), marks)


class QMazeEnv(MazeEnv):
    """The slippery QMaze: observes the state index, moves as intended with probability ``move_prob``.

    Same arguments as :class:`MazeEnv`, with ``move_prob=0.6`` by default.
    """

    default_move_prob = 0.6

    def _observation_spec(self, shape) -> Composite:
        return Composite(
            observation=Categorical(self.size * self.size, shape=shape, dtype=torch.int64, device=self.device),
            shape=shape,
        )

    def _observe(self) -> dict:
        return {"observation": self._pos.reshape(self.batch_size).clone()}
