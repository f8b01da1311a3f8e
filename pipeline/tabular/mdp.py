"""A known finite MDP as a transition table: what the fast engine steps and the exact solvers solve.

Outcome ``k`` of action ``a`` in state ``s`` happens with ``prob[s, a, k]``, leads to
``next[s, a, k]`` with ``reward[s, a, k]``, and ends the episode when ``done[s, a, k]``
(``success[s, a, k]`` when it ends it at the goal). Episodes start in ``starts`` with
``start_prob``; optionally, stepping back onto this episode's start from another state pays
``start_reward`` instead (the maze's -5 for returning to the entrance). The maze is one instance
(:meth:`FiniteMDP.from_maze`), gymnasium's toy-text envs others, built from their own ``P``
(:meth:`FiniteMDP.from_gym`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import torch

from pipeline.run.errors import ConfigError
from pipeline.tabular.dp import TabularModel, gym_model

TOY_TEXT = ("FrozenLake-v1", "FrozenLake8x8-v1", "CliffWalking-v1", "Taxi-v4")


@dataclass
class FiniteMDP:
    """A finite episodic MDP (see the module docstring); tensors on one device."""

    next: torch.Tensor  # [S, A, K] long
    prob: torch.Tensor  # [S, A, K] float64
    reward: torch.Tensor  # [S, A, K] float64
    done: torch.Tensor  # [S, A, K] bool
    success: torch.Tensor  # [S, A, K] bool
    starts: torch.Tensor  # [E] long
    start_prob: torch.Tensor  # [E] float64
    max_steps: int
    start_reward: float | None = None
    name: str = "mdp"
    dp_model: Any = None  # the exact solvers' model (one reward variant per start where start_reward applies)

    def __post_init__(self):
        S, A, K = self.next.shape
        if self.max_steps < 1:
            raise ConfigError(f"max_steps must be >= 1, got {self.max_steps}")
        if not torch.allclose(self.prob.sum(-1), torch.ones(S, A, dtype=self.prob.dtype), atol=1e-6):
            raise ConfigError("outcome probabilities of every (state, action) must sum to 1")
        if self.dp_model is None:
            self.dp_model = TabularModel(self.next, self.prob, self.reward, self.done)

    @property
    def num_states(self) -> int:
        return self.next.shape[0]

    @property
    def num_actions(self) -> int:
        return self.next.shape[1]

    @classmethod
    def from_maze(cls, maze_model_, move_prob: float | None = None, max_steps: int = 1, *, slip=None) -> FiniteMDP:
        """The QMaze: 4 outcomes (the moves), the intended one with probability ``move_prob`` (the coursework's
        "slip"; ``slip=`` is accepted as its name)."""
        from pipeline.envs.maze.table import move_prob_of

        move_prob = move_prob_of(move_prob, slip, 0.6)
        m = maze_model_
        moves = m.move_probabilities(move_prob).double()  # [A, K]
        S = m.num_states
        nxt = m.next_state[:, None, :].expand(S, 4, 4).contiguous()
        reward = m.reward.double()[:, None, :].expand(S, 4, 4).contiguous()
        done = m.terminal[:, None, :].expand(S, 4, 4).contiguous()
        prob = moves[None].expand(S, 4, 4).contiguous()
        from pipeline.envs.maze import ENTRANCE_REWARD
        from pipeline.tabular.variants import maze_variants

        starts = m.entrances.long()
        return cls(
            nxt,
            prob,
            reward,
            done,
            done & (nxt == m.exit_state),
            starts,
            torch.full((len(starts),), 1.0 / len(starts), dtype=torch.float64),
            int(max_steps),
            start_reward=ENTRANCE_REWARD,
            name=f"QMaze-{m.size}",
            dp_model=maze_variants(m, move_prob),
        )

    @classmethod
    def from_gym(cls, env_id: str) -> FiniteMDP:
        """A gymnasium toy-text env from its own ``P``, ``initial_state_distrib`` and time limit."""
        env = gym.make(env_id)
        base = env.unwrapped
        if not hasattr(base, "P"):
            raise ConfigError(f"{env_id!r} has no transition table P; allowed: toy-text envs such as {TOY_TEXT}")
        model = gym_model(env)
        isd = torch.as_tensor(base.initial_state_distrib, dtype=torch.float64)  # type: ignore[attr-defined]
        starts = isd.nonzero().flatten()
        limit = (env.spec.max_episode_steps if env.spec else None) or 10 * model.num_states
        env.close()
        # success: an end at the best reward among the ends (FrozenLake's goal, not its holes)
        best = model.reward[model.done].max() if model.done.any() else 0.0
        success = model.done & (model.reward >= best)
        return cls(
            model.next,
            model.prob.double(),
            model.reward.double(),
            model.done,
            success,
            starts,
            isd[starts] / isd[starts].sum(),
            int(limit),
            name=env_id,
            dp_model=model,
        )
