"""The maze's MDP once per possible entrance, solved a chunk of entrances at a time.

Stepping back onto this episode's entrance pays -5, so the maze is one MDP per entrance ``e`` (its "variant"),
which differ only in that reward. The exact judge needs of variant ``e`` only its value at ``e`` (the episode starts
there) and, for the maps, the mean over the variants of ``V`` and ``Q``: so the variants are built
:data:`CHUNK_ELEMENTS` (variants x states) at a time, solved, reduced to those figures and dropped, and the judge's
memory grows with the states, not with states x entrances (at size 500: ~0.8 GB at a sweep's peak for 498
variants, where all at once took ~24 GB). Below ``CHUNK_ELEMENTS`` (every size up to ~150) there is one chunk and the
figures are those of solving every variant at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import torch

from pipeline.envs.maze.table import move_prob_of
from pipeline.tabular.dp import MovesModel, _reward_sa

CHUNK_ELEMENTS = 4_000_000


@dataclass
class EntranceVariants:
    """The maze's dynamics (``base``: its rewards without the entrance's -5) and one reward variant per entrance,
    made on demand (:meth:`chunk`). Exposes ``next``, ``prob``, ``done`` as the exact solvers' models do."""

    base: MovesModel
    env_model: Any  # the MazeModel: rewards_for_entrance
    entrances: torch.Tensor  # [E]

    @property
    def num_states(self) -> int:
        return self.base.num_states

    @property
    def num_variants(self) -> int:
        return len(self.entrances)

    @property
    def next(self):
        return self.base.next

    @property
    def prob(self):
        return self.base.prob

    @property
    def done(self):
        return self.base.done

    def chunk(self, lo: int, hi: int) -> MovesModel:
        """The variants ``lo:hi`` as a model with a batch of rewards ``[hi - lo, S, 4]``."""
        rewards = self.env_model.rewards_for_entrance(self.entrances[lo:hi])
        return MovesModel(self.base.next_sk, self.base.done_sk, rewards, self.base.moves)


def maze_variants(env_model, move_prob: float | None = None, *, slip: float | None = None) -> EntranceVariants:
    """The exact solvers' model of a :class:`~pipeline.envs.maze.MazeModel` (see the module docstring)."""
    moves = env_model.move_probabilities(move_prob_of(move_prob, slip, 0.6))
    base = MovesModel(env_model.next_state, env_model.terminal, env_model.reward, moves)
    return EntranceVariants(base, env_model, env_model.entrances)


def chunks(model, elements: int = CHUNK_ELEMENTS) -> Iterator[tuple[slice, Any]]:
    """``(variants, model)`` pairs covering every variant of ``model``, at most ``elements`` variants x states each;
    a model without variants is one pair (``slice(None)``)."""
    if not isinstance(model, EntranceVariants):
        yield slice(None), model
        return
    step = max(1, elements // model.num_states)
    for lo in range(0, model.num_variants, step):
        hi = min(model.num_variants, lo + step)
        yield slice(lo, hi), model.chunk(lo, hi)


def at_starts(V: torch.Tensor, starts: torch.Tensor) -> torch.Tensor:
    """The value ``[len(starts)]`` of each start: in its own variant (``V [C, S]``, row ``i`` the variant of
    ``starts[i]``) or in the one model (``V [S]``)."""
    if V.ndim == 2:
        return V[torch.arange(len(starts)), starts]
    return V[starts]


def over_variants(
    model, starts: torch.Tensor, solve: Callable[[Any], torch.Tensor], elements: int = CHUNK_ELEMENTS
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(at each start [E], mean over the variants [S])`` of ``solve(chunk) -> V``, a chunk at a time."""
    values, count = [], 0
    total: Any = 0.0
    for variants, part in chunks(model, elements):
        V = solve(part)
        values.append(at_starts(V, starts[variants]))
        flat = V.reshape(-1, V.shape[-1])
        total, count = total + flat.sum(0), count + flat.shape[0]
    return torch.cat(values), total / count


def mean_reward_sa(model, elements: int = CHUNK_ELEMENTS) -> torch.Tensor:
    """The expected reward ``[S, A]`` of each action, averaged over the variants."""
    total: Any = 0.0
    count = 0
    for _, part in chunks(model, elements):
        r = _reward_sa(part)
        r = r.reshape(-1, *r.shape[-2:])
        total, count = total + r.sum(0), count + r.shape[0]
    return total / count
