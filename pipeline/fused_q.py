"""Tabular Q-learning on the QMaze with the policy, the env step and the TD update fused into one
compiled loop: the fast engine of ``recipes/qmaze_tabular.py``.

Why it exists: through TorchRL's ``Collector`` every batched step costs ~0.6 ms of TensorDict
work whatever the batch, so at the fair batch of B = 100 mazes the chain ran 0.7x a plain
NumPy loop (``docs/benchmarks.md``). Here one call runs ``steps_per_call`` steps of B agents as
one ``torch._higher_order_ops.scan`` compiled by ``torch.compile`` with the C++ wrapper (~14 µs
per batched step of 100 agents at size 40), and every step updates the table at once, like the
textbook algorithm.

It is the same learner as the chain, step for step:

- the env: :class:`~pipeline.envs.maze.QMazeEnv`'s dynamics from its :class:`MazeModel`
  (intended move with probability ``slip``, otherwise one of the three others uniformly; -5
  for a wall or for stepping back onto this episode's entrance; ``size**2`` at the exit;
  truncation after ``max_steps``; a new entrance at every reset);
- the policy: epsilon-greedy on ``argmax_a Q(s, a)`` (first maximum, as ``QValueModule``),
  epsilon ``eps_init * decay**k`` floored at ``eps_end`` after ``k`` finished episodes;
- the update: one SGD step of :class:`~pipeline.losses.q_learning.TabularTDLoss`
  (``q_learning``) with ``lr = alpha`` on the B transitions of the step, i.e.
  ``Q(s, a) += alpha * mean(target - Q(s, a))`` over the agents that took ``(s, a)``
  (the loss's 1/count weight), target ``r + gamma * max_a' Q(s', a')`` unless terminated.

The random numbers are drawn outside the compiled loop from the engine's own generator, so
the compiled and the eager engine (``compile=False``) follow the same trajectory (tested).
"""

from __future__ import annotations

import math
import time
import warnings

import torch
from tensordict import TensorDict
from torch._higher_order_ops import scan

from pipeline.envs.maze import ENTRANCE_REWARD, MazeModel
from pipeline.errors import ConfigError

# uniforms per agent and step: explore? (below epsilon; rescaled, the random action), slip? (at or
# above slip; rescaled, which other move), next entrance
_U_EXPLORE, _U_SLIP, _U_ENTRANCE = range(3)
_NUM_U = 3


class FusedQLearning:
    """B agents on one maze sharing one Q table, learning at every step.

    Args:
        model: the maze's :class:`~pipeline.envs.maze.MazeModel`.
        table: ``[num_states, 4]`` tensor updated in place (e.g. ``QTable.tables.data[0]``).
        num_envs: agents B.
        alpha, gamma: the TD step size and discount.
        slip: probability of the intended move.
        max_steps: episode cap (truncation; bootstraps from the last state).
        eps_init, eps_end, decay: epsilon ``max(eps_end, eps_init * decay**k)``.
        seed: seed of the engine's generator (entrances, exploration, slips).
        steps_per_call: steps run by one compiled call.
        compile: compile the loop with ``torch.compile`` (False: the same loop, eagerly).

    Examples:
        >>> from pipeline.envs.maze_layout import prim_maze
        >>> model = MazeModel(prim_maze(9, seed=0))
        >>> engine = FusedQLearning(model, torch.zeros(81, 4), num_envs=4, alpha=0.1, gamma=0.9,
        ...                         slip=0.6, max_steps=800, seed=0, compile=False)
        >>> batch = engine.run_call()
        >>> int(batch["frames"])
        64
    """

    def __init__(self, model: MazeModel, table: torch.Tensor, *, num_envs: int, alpha: float, gamma: float,
                 slip: float, max_steps: int, eps_init: float = 1.0, eps_end: float = 0.0, decay: float = 0.999,
                 seed: int = 0, steps_per_call: int = 16, compile: bool = True):
        if table.shape != (model.num_states, 4):
            raise ConfigError(f"table must have shape ({model.num_states}, 4), got {tuple(table.shape)}")
        if num_envs < 1 or steps_per_call < 1 or max_steps < 1:
            raise ConfigError(f"num_envs, steps_per_call and max_steps must be >= 1, got {num_envs}, "
                              f"{steps_per_call}, {max_steps}")
        if not (0 <= alpha <= 1 and 0 <= gamma < 1 and 0 <= slip <= 1 and 0 < decay <= 1
                and 0 <= eps_end <= eps_init <= 1):
            raise ConfigError(f"need 0 <= alpha <= 1, 0 <= gamma < 1, 0 <= slip <= 1, 0 < decay <= 1 and "
                              f"0 <= eps_end <= eps_init <= 1, got alpha {alpha}, gamma {gamma}, slip {slip}, "
                              f"decay {decay}, eps_end {eps_end}, eps_init {eps_init}")
        self.table, self.num_envs, self.steps_per_call = table, num_envs, steps_per_call
        self.alpha, self.gamma, self.slip, self.max_steps = float(alpha), float(gamma), float(slip), int(max_steps)
        self.eps_init, self.eps_end, self.log_decay = float(eps_init), float(eps_end), math.log(decay)
        dev = table.device
        self._next = model.next_state.flatten().to(dev)
        self._reward = model.reward.flatten().to(dev, table.dtype)
        self._terminal = model.terminal.flatten().to(dev)
        self._hits_wall = model.hits_wall.flatten().to(dev)
        self._entrances = model.entrances.to(dev)
        self.rng = torch.Generator(device=dev).manual_seed(int(seed))
        first = self._entrances[self._draw(torch.rand(num_envs, generator=self.rng, device=dev))]
        self.state = {"pos": first, "entrance": first.clone(),
                      "length": torch.zeros(num_envs, dtype=torch.long, device=dev),
                      "ret": torch.zeros(num_envs, dtype=table.dtype, device=dev),
                      "finished": torch.zeros((), dtype=torch.long, device=dev)}
        self.compiled = compile
        self._call = (torch.compile(self._loop, dynamic=False, fullgraph=True, options={"cpp_wrapper": True})
                      if compile else self._loop)

    @property
    def finished(self) -> int:
        """Episodes finished so far, over all agents."""
        return int(self.state["finished"])

    def _draw(self, u: torch.Tensor) -> torch.Tensor:
        return (u * len(self._entrances)).long().clamp(max=len(self._entrances) - 1)

    def _loop(self, Q, pos, entrance, length, ret, finished, u, limit, rates):
        # rates = [alpha, eps_init, eps_end] as a tensor, so that greedy evaluation reuses the compiled loop
        B, S = self.num_envs, Q.shape[0] * 4
        ones = torch.ones(B, dtype=Q.dtype, device=Q.device)

        def step(carry, ut):
            Q, pos, entrance, length, ret, finished, err_sum, live_steps = carry
            live = finished < limit  # learning stops at the step that finishes the budget's last episode
            eps = torch.maximum(rates[1] * torch.exp(finished.to(torch.float64) * self.log_decay), rates[2])
            flat = Q.view(-1)
            greedy = Q[pos].argmax(-1)
            u_explore, u_slip = ut[_U_EXPLORE].to(torch.float64), ut[_U_SLIP].to(torch.float64)
            random_action = (u_explore / eps.clamp(min=1e-300) * 4).long().clamp(0, 3)
            action = torch.where(u_explore < eps, random_action, greedy)
            shift = ((u_slip - self.slip) / max(1.0 - self.slip, 1e-300) * 3).long().clamp(0, 2)
            move = torch.where(u_slip >= self.slip, (action + 1 + shift) % 4, action)
            sm = pos * 4 + move
            nxt = self._next[sm]
            reward = torch.where((nxt == entrance) & ~self._hits_wall[sm], ENTRANCE_REWARD, self._reward[sm])
            terminated = self._terminal[sm]
            pair = pos * 4 + action
            target = reward + self.gamma * (~terminated).to(Q.dtype) * Q[nxt].amax(-1)
            err = target - flat[pair]
            count = torch.zeros(S, dtype=Q.dtype, device=Q.device).index_add(0, pair, ones)
            Q = flat.index_add(0, pair, (rates[0] * live).to(Q.dtype) * err / count[pair]).view_as(Q)
            length, ret = length + 1, ret + reward
            done = terminated | (length >= self.max_steps)
            row = torch.stack([torch.where(done & live, ret, float("nan")), length.to(Q.dtype), terminated.to(Q.dtype)])
            finished = finished + (done & live).sum()
            fresh = self._entrances[self._draw(ut[_U_ENTRANCE])]
            entrance = torch.where(done, fresh, entrance)
            pos = torch.where(done, fresh, nxt)
            length = torch.where(done, 0, length)
            ret = torch.where(done, 0.0, ret)
            return (Q, pos, entrance, length, ret, finished, err_sum + live * err.abs().sum(), live_steps + live), row

        zero = torch.zeros((), dtype=torch.long, device=Q.device)
        init = (Q.clone(), pos, entrance, length, ret, finished, torch.zeros((), dtype=Q.dtype, device=Q.device), zero)
        carry, log = scan(step, init, u)
        return (*carry[:6], log, carry[6], carry[7])

    def _rates(self, alpha: float, eps_init: float, eps_end: float) -> torch.Tensor:
        return torch.tensor([alpha, eps_init, eps_end], dtype=torch.float64, device=self.table.device)

    def compile_now(self) -> float:
        """Compile the loop (one call on throwaway copies, no random numbers drawn); returns its seconds.

        Where compilation fails (no C++ compiler, say) the engine warns once and runs the same
        loop eagerly: the same numbers, ~30x slower (``self.compiled`` then reads False)."""
        if not self.compiled:
            return 0.0
        t0 = time.perf_counter()
        u = torch.zeros(self.steps_per_call, _NUM_U, self.num_envs, device=self.table.device)
        try:
            self._call(self.table.clone(), *(v.clone() for v in self.state.values()), u, self._limit(None),
                       self._rates(0.0, 0.0, 0.0))
        except Exception as err:  # inductor raises many kinds; the eager loop is the same computation
            first = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
            warnings.warn(f"torch.compile of the fused Q-learning loop failed ({type(err).__name__}: {first}); "
                          "running it eagerly (same numbers, slower)", RuntimeWarning, stacklevel=2)
            self.compiled, self._call = False, self._loop
        return time.perf_counter() - t0

    def _limit(self, episodes: int | None) -> torch.Tensor:
        return torch.tensor(2**62 if episodes is None else int(episodes), device=self.table.device)

    def run_call(self, episodes: int | None = None) -> TensorDict:
        """Run ``steps_per_call`` steps, learning until ``episodes`` episodes have finished in all
        (None: no limit; past it the agents still move, but nothing is learned or counted).

        Returns the finished episodes in the order they finished (``episode_reward``,
        ``step_count``), ``td_error`` (mean absolute) and ``frames`` (env steps that learned)."""
        u = torch.rand(self.steps_per_call, _NUM_U, self.num_envs, generator=self.rng, device=self.table.device)
        s = self.state
        Q, pos, entrance, length, ret, finished, log, err_sum, live_steps = self._call(
            self.table, s["pos"], s["entrance"], s["length"], s["ret"], s["finished"], u, self._limit(episodes),
            self._rates(self.alpha, self.eps_init, self.eps_end))
        self.table.copy_(Q)
        self.state = {"pos": pos, "entrance": entrance, "length": length, "ret": ret, "finished": finished}
        done = ~log[:, 0].isnan()  # [T, B], time-major
        frames = int(live_steps) * self.num_envs
        return TensorDict(episode_reward=log[:, 0][done], step_count=log[:, 1][done].long(),
                          td_error=err_sum / max(frames, 1), frames=torch.tensor(frames))

    def evaluate_greedy(self, episodes: int, seed: int) -> TensorDict:
        """``episodes`` greedy episodes on the current table (epsilon 0, nothing learned), on the
        same compiled loop: rounds of B fresh agents from a generator seeded with ``seed``, each
        agent's first episode. Returns ``success`` (reached the exit within ``max_steps``),
        ``step_count`` and ``episode_reward`` per episode."""
        if episodes < 1:
            raise ConfigError(f"episodes must be >= 1, got {episodes}")
        dev, B = self.table.device, self.num_envs
        rng = torch.Generator(device=dev).manual_seed(int(seed))
        rates, limit = self._rates(0.0, 0.0, 0.0), self._limit(None)
        rows = []
        while sum(r.shape[-1] for r in rows) < episodes:
            first = self._entrances[self._draw(torch.rand(B, generator=rng, device=dev))]
            state = (first, first.clone(), torch.zeros(B, dtype=torch.long, device=dev),
                     torch.zeros(B, dtype=self.table.dtype, device=dev), torch.zeros((), dtype=torch.long, device=dev))
            result = torch.full((3, B), float("nan"), dtype=self.table.dtype, device=dev)
            while result[0].isnan().any():
                u = torch.rand(self.steps_per_call, _NUM_U, B, generator=rng, device=dev)
                _, *state, log, _, _ = self._call(self.table, *state, u, limit, rates)
                done = ~log[:, 0].isnan()  # [T, B]
                new = done.any(0) & result[0].isnan()
                at = done.float().argmax(0)
                result[:, new] = log[at, :, torch.arange(B, device=dev)].T[:, new]
            rows.append(result)
        result = torch.cat(rows, -1)[:, :episodes]
        return TensorDict(success=result[2].bool(), step_count=result[1].long(), episode_reward=result[0])
