"""The fast tabular engine: B agents on a known finite MDP (:class:`~pipeline.tabular.mdp.FiniteMDP`) sharing one Q
table; policy, env step, TD update and Dyna-Q's planning fused: ``steps_per_call`` steps as one ``scan``, compiled
where that pays (:meth:`TabularEngine.run_call`), each step updating the table like the textbook algorithm (why,
and its cost against TorchRL's ``Collector``: docs/benchmarks.md).

It is the Collector chain's learner, step for step (``tests/tabular/test_engine.py``):

- the env: the MDP's outcome ``k`` drawn from ``prob[s, a]``; ``start_reward`` for stepping back onto the
  episode's start; truncation after ``max_steps`` (bootstrapping from the last state); a new start at every reset;
- the policy: epsilon-greedy on ``argmax_a Q(s, a)`` (first maximum, as ``QValueModule``), epsilon
  :func:`~pipeline.modules.exploration.epsilon_at` after ``k`` finished episodes;
- the update: one SGD step (``lr = alpha``) of :class:`~pipeline.losses.q_learning.TabularTDLoss` (Q-learning) on
  the B transitions of the step (:func:`~pipeline.tabular.updates.td_update`);
- Dyna-Q (``planning = n > 0``): after every call of ``T`` steps its ``T * B`` transitions are counted into
  :class:`~pipeline.modules.dyna.DynaModel`, then ``T`` rounds of ``n * B`` planning updates
  (:func:`~pipeline.tabular.updates.plan_rounds`; ``replay``: each agent's own path, last step first, as the first),
  ``n`` per real step and agent, as the chain's batches; and/or (``sweeps = m > 0``, first, eagerly) ``m`` synchronous
  sweeps of the same expected update over every tried pair (value iteration on the learned model); and/or
  (``solve_every = c > 0``, last) every ``c`` calls the table set to the learned model's exact optimum
  (:func:`~pipeline.tabular.model_solve.solve_learned`, its pseudo-outcome at the table's initial values).

Optimistic initial values are the table's initial values. The random numbers are drawn outside the loop from the
engine's own generator, so the compiled and the eager engine follow the same trajectory (tested).
"""

from __future__ import annotations

import math
import time
from typing import Literal

import torch
from tensordict import TensorDict
from torch._higher_order_ops import scan

from pipeline.modules.dyna import DynaModel, count_visits, exploration_bonus
from pipeline.modules.exploration import epsilon_tensor
from pipeline.run.errors import ConfigError
from pipeline.tabular.compiling import CompiledLoops
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.model_solve import solve_learned
from pipeline.tabular.updates import plan_rounds, sweep_updates, td_update

# uniforms per agent and step: explore? (below epsilon; rescaled, the random action), outcome, next start
_U_EXPLORE, _U_OUTCOME, _U_START = range(3)
_NUM_U = 3


class TabularEngine(CompiledLoops):
    """B agents on one finite MDP sharing one Q table, learning at every step.

    Args:
        mdp: the :class:`FiniteMDP`.
        table: ``[num_states, num_actions]`` tensor updated in place (e.g. ``QTable.tables.data[0]``).
        num_envs, alpha, gamma: agents B, the TD step size and the discount.
        eps_init, eps_end, decay: epsilon ``max(eps_end, eps_init * decay**k)``.
        bonus: ``beta`` of the count-based exploration bonus (0: none).
        planning: Dyna-Q planning updates per real step and agent (0: plain Q-learning).
        replay: the first planning update of each agent's step replays its own path of the call backward.
        sweeps: after each call, synchronous sweeps of expected updates over every tried pair (0: none).
        solve_every: every this many calls, the table set to the learned model's exact optimum (0: never).
        model_slots: outcomes the Dyna model keeps per pair.
        seed, steps_per_call: seed of the engine's generator, steps run by one call.
        compile: ``"on"``: compile the loops (``torch.compile``); ``"off"``: eager, the same numbers; ``"auto"``:
            eager until that has cost what compiling would, then compiled if the rest pays for it (:meth:`run_call`).

    Examples:
        >>> from pipeline.envs.maze import MazeModel
        >>> from pipeline.envs.maze.layout import prim_maze
        >>> mdp = FiniteMDP.from_maze(MazeModel(prim_maze(9, seed=0)), move_prob=0.6, max_steps=800)
        >>> engine = TabularEngine(mdp, torch.zeros(81, 4), num_envs=4, alpha=0.1, gamma=0.9, seed=0, compile="off")
        >>> int(engine.run_call()["frames"])
        64
    """

    def __init__(
        self,
        mdp: FiniteMDP,
        table: torch.Tensor,
        *,
        num_envs: int,
        alpha: float,
        gamma: float,
        eps_init: float = 1.0,
        eps_end: float = 0.0,
        decay: float = 0.999,
        bonus: float = 0.0,
        planning: int = 0,
        replay: bool = False,
        sweeps: int = 0,
        solve_every: int = 0,
        model_slots: int = 8,
        seed: int = 0,
        steps_per_call: int = 16,
        compile: Literal["auto", "on", "off"] = "on",
    ):
        S, A, K = mdp.next.shape
        if table.shape != (S, A):
            raise ConfigError(f"table must have shape ({S}, {A}), got {tuple(table.shape)}")
        counts = (num_envs, steps_per_call, model_slots, planning, sweeps, solve_every)
        if min(counts[:3]) < 1 or min(counts[3:]) < 0 or not 0 <= bonus < math.inf:
            raise ConfigError(
                "need num_envs, steps_per_call, model_slots >= 1, planning, sweeps, solve_every >= 0 and a finite "
                f"bonus >= 0, got {', '.join(map(str, counts))}, {bonus}"
            )
        if not (0 <= alpha <= 1 and 0 <= gamma <= 1 and 0 < decay <= 1 and 0 <= eps_end <= eps_init <= 1):
            raise ConfigError(
                f"need 0 <= alpha <= 1, 0 <= gamma <= 1, 0 < decay <= 1, 0 <= eps_end <= eps_init <= 1, got alpha "
                f"{alpha}, gamma {gamma}, decay {decay}, eps_end {eps_end}, eps_init {eps_init}"
            )
        self.mdp, self.table, self.num_envs, self.steps_per_call = mdp, table, num_envs, steps_per_call
        self.num_actions, self.K = A, K
        self.alpha, self.gamma, self.bonus = float(alpha), float(gamma), float(bonus)
        self.planning, self.sweeps, self.replay = int(planning), int(sweeps), bool(replay) and planning > 0
        self.eps_init, self.eps_end, self.log_decay = float(eps_init), float(eps_end), math.log(decay)
        dev, dt = table.device, table.dtype
        self._next = mdp.next.reshape(-1).to(dev)
        self._reward = mdp.reward.reshape(-1).to(dev, dt)
        self._done = mdp.done.reshape(-1).to(dev)
        self._success = mdp.success.reshape(-1).to(dev)
        prob = mdp.prob.reshape(S * A, K).to(dev)
        self._cum = prob.cumsum(-1)
        self._last_outcome = K - 1 - (prob > 0).flip(-1).long().argmax(-1)  # last outcome with p > 0
        self._starts = mdp.starts.to(dev)
        self._start_cum = mdp.start_prob.to(dev).cumsum(0)
        self._start_reward = mdp.start_reward
        self.max_steps = int(mdp.max_steps)
        self.rng = torch.Generator(device=dev).manual_seed(int(seed))
        first = self._draw_start(torch.rand(num_envs, generator=self.rng, device=dev))
        self.state = dict(pos=first, start=first.clone(), length=torch.zeros(num_envs, dtype=torch.long, device=dev))
        self.state["ret"] = torch.zeros(num_envs, dtype=dt, device=dev)
        self.state["finished"] = torch.zeros((), dtype=torch.long, device=dev)
        self.state["visits"] = torch.zeros(S * A, dtype=torch.float64, device=dev)
        self.model = DynaModel(S, A, model_slots).to(dev) if planning or sweeps or solve_every else None
        self.solve_every, self.calls, self.init = int(solve_every), 0, table.clone()  # the pseudo-outcome's values
        if compile not in ("auto", "on", "off"):
            raise ValueError(f"compile must be auto, on or off, got {compile!r}")
        self.auto, self.compiled, self.compile_seconds, self.eager_seconds = compile == "auto", False, 0.0, 0.0
        self._call, self._plan = self._loop, self._plan_loop
        if compile == "on":
            self._compile()

    num_uniforms = _NUM_U  # per agent and step

    @property
    def finished(self) -> int:
        """Episodes finished so far, over all agents."""
        return int(self.state["finished"])

    def _draw_start(self, u: torch.Tensor) -> torch.Tensor:
        idx = torch.searchsorted(self._start_cum, u.to(self._start_cum.dtype), right=True)
        return self._starts[idx.clamp(max=len(self._starts) - 1)]

    def _env_step(self, pos, action, start, u_outcome):
        sa = pos * self.num_actions + action
        k = (u_outcome.to(self._cum.dtype)[:, None] >= self._cum[sa]).sum(-1)
        k = torch.minimum(k, self._last_outcome[sa])
        sak = sa * self.K + k
        nxt = self._next[sak]
        reward = self._reward[sak]
        if self._start_reward is not None:
            reward = torch.where((nxt == start) & (nxt != pos), self._start_reward, reward)
        return sa, nxt, reward, self._done[sak], self._success[sak]

    def _loop(self, Q, pos, start, length, ret, finished, visits, u, limit, rates):
        # rates = [alpha, eps_init, eps_end] as a tensor, so that a greedy run reuses the compiled loop
        A = self.num_actions

        def step(carry, ut):
            Q, pos, start, length, ret, finished, err_sum, live_steps, *visits = carry
            visits = visits[0] if visits else None
            live = finished < limit  # learning stops at the step that finishes the budget's last episode
            alpha_live = (rates[0] * live).to(Q.dtype)
            eps = epsilon_tensor(finished, rates[1], rates[2], self.log_decay)
            u_explore = ut[_U_EXPLORE].to(torch.float64)
            random_action = (u_explore / eps.clamp(min=1e-300) * A).long().clamp(0, A - 1)
            action = torch.where(u_explore < eps, random_action, Q.view(-1, A)[pos].argmax(-1))
            sa, nxt, reward, terminated, success = self._env_step(pos, action, start, ut[_U_OUTCOME])
            # the update (visits first: the bonus counts this visit; carried only for the bonus, as a carry
            # returned unchanged would alias)
            r = reward
            if self.bonus > 0:
                visits = count_visits(visits, sa, live.to(visits.dtype))
                r = reward + exploration_bonus(visits, sa, self.bonus).to(Q.dtype)
            Q, err = td_update(Q, sa, r, nxt, terminated, self.gamma, A, alpha_live)
            length, ret = length + 1, ret + reward
            done = terminated | (length >= self.max_steps)
            row = torch.stack(
                [torch.where(done & live, ret, float("nan")), length.to(Q.dtype), (success & done).to(Q.dtype)]
            )
            outputs = (row,)
            if self.model is not None:  # the call's transitions, for the model (reward bits carried in an int64)
                outputs += (
                    torch.stack(
                        [torch.where(live, sa, -1), nxt, reward.to(torch.float64).view(torch.long), terminated.long()]
                    ),
                )
            finished = finished + (done & live).sum()
            fresh = self._draw_start(ut[_U_START])
            start = torch.where(done, fresh, start)
            pos = torch.where(done, fresh, nxt)
            length = torch.where(done, 0, length)
            ret = torch.where(done, 0.0, ret)
            return (
                Q,
                pos,
                start,
                length,
                ret,
                finished,
                err_sum + live * err,
                live_steps + live,
                *((visits,) if self.bonus > 0 else ()),
            ), outputs

        zero = torch.zeros((), dtype=torch.long, device=Q.device)
        init = (
            Q.clone().reshape(-1),
            pos,
            start,
            length,
            ret,
            finished,
            torch.zeros((), dtype=Q.dtype, device=Q.device),
            zero,
            *((visits,) if self.bonus > 0 else ()),
        )
        carry, (log, *transitions) = scan(step, init, u)
        transitions = transitions[0] if transitions else log
        Q_new, pos, start, length, ret, finished, err_sum, live_steps, *new_visits = carry
        visits = new_visits[0] if new_visits else visits
        return Q_new.view_as(Q), pos, start, length, ret, finished, visits, err_sum, live_steps, log, transitions

    def _plan_loop(self, Q, visits, next_state, count, reward_sum, terminated, visited, num_visited, u, live, recent):
        return plan_rounds(
            Q, visits, next_state, count, reward_sum, terminated, visited, num_visited, u, live,
            self.num_actions, self.model.slots, self.gamma, self.bonus, recent if self.replay else None,
        )  # fmt: skip

    def _rates(self, alpha: float, eps_init: float, eps_end: float) -> torch.Tensor:
        return torch.tensor([alpha, eps_init, eps_end], dtype=torch.float64, device=self.table.device)

    def _limit(self, episodes: int | None) -> torch.Tensor:
        return torch.tensor(2**62 if episodes is None else int(episodes), device=self.table.device)

    def run_call(self, episodes: int | None = None) -> TensorDict:
        """Run ``steps_per_call`` steps, learning until ``episodes`` episodes have finished in all
        (None: no limit; past it the agents still move, but nothing is learned or counted); then, with
        Dyna-Q, count the call's transitions into the model and run its planning updates.

        With ``compile="auto"`` the call runs eagerly and then compiles the loops once the eager calls have cost
        what compiling would and what is left can pay for it (:meth:`_compile_pays`); the numbers are the same
        either way.

        Returns the finished episodes in the order they finished (``episode_reward``,
        ``step_count``, ``success``), ``td_error`` (mean absolute) and ``frames`` (env steps that learned)."""
        t0 = time.perf_counter()
        out = self._run_call(episodes)
        if self.auto and self._compile_pays(time.perf_counter() - t0, episodes):
            self.compile_now()
        return out

    def _run_call(self, episodes: int | None) -> TensorDict:
        dev, T, B = self.table.device, self.steps_per_call, self.num_envs
        u = torch.rand(T, _NUM_U, B, generator=self.rng, device=dev)
        live_before = self.finished < (2**62 if episodes is None else episodes)
        Q, *state, err_sum, live_steps, log, transitions = self._call(
            self.table,
            *self.state.values(),
            u,
            self._limit(episodes),
            self._rates(self.alpha, self.eps_init, self.eps_end),
        )
        self.table.copy_(Q)
        self.state = dict(zip(self.state, state, strict=False))
        model, live = self.model, torch.tensor(live_before, device=dev)
        if model is not None:  # Dyna: count the call's transitions, then plan (sweeps, or rounds of random pairs)
            sa, nxt, reward, term = transitions.transpose(0, 1).reshape(4, -1)
            keep = sa >= 0
            model.update_from(sa[keep], nxt[keep], reward[keep].view(torch.float64), term[keep].bool())
            visits, A = self.state["visits"], self.num_actions
            if self.sweeps and live_before:
                args = (self.sweeps, A, model.slots, self.gamma, self.bonus)
                self.table.copy_(sweep_updates(self.table, visits, model.tensors(), *args))
            if self.planning:
                up = torch.rand(T, self.planning * B, generator=self.rng, device=dev)
                recent = transitions[:, 0].flip(0)  # [T, B]: the call's pairs, last step first (-1: not live)
                self.table.copy_(self._plan(self.table, visits, *model.tensors(), up, live, recent))
            self.calls += 1
            if self.solve_every and live_before and self.calls % self.solve_every == 0:
                self.table.copy_(solve_learned(model, self.init, self.table.argmax(-1), self.gamma)[0])
        done = ~log[:, 0].isnan()  # [T, B], time-major
        frames = int(live_steps) * B
        return TensorDict(
            episode_reward=log[:, 0][done],
            step_count=log[:, 1][done].long(),
            success=log[:, 2][done].bool(),
            td_error=err_sum / max(frames, 1),
            frames=torch.tensor(frames),
        )
