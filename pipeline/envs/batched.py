"""A batched ``EnvBase`` for gymnasium's classic-control physics, stepped without transforms.

A subclass gives the equations (:meth:`BatchedPhysicsEnv.physics`), the observation, the reset draw and
its specs; this base keeps what TorchRL's ``StepCounter`` and ``RewardSum`` would add (``step_count``,
the time limit, ``episode_reward``), seeds sub-env ``i`` with ``np.random.default_rng(seed + i)`` as
gymnasium's vector env does, and steps in one trusted pass:

- :meth:`step_and_maybe_reset` (what TorchRL's ``Collector`` calls every step) is the step, TorchRL's
  ``step_mdp`` and the partial reset of the finished sub-envs, with no transform, spec check or key
  search; the tests prove it equal to :class:`~torchrl.envs.EnvBase`'s generic path and to the
  ``StepCounter`` + ``RewardSum`` chain, batch for batch.
- On CPU the state is a numpy array (at these sizes a numpy operation is several times cheaper than a
  torch one: docs/design.md), so the same equations, written once for an array module ``xp``, run in
  numpy there and in torch on other devices.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from pipeline.envs.specs import done_spec
from pipeline.run.errors import ConfigError

_NUMPY = {torch.float32: np.float32, torch.float64: np.float64, torch.int64: np.int64, torch.bool: np.bool_}


class BatchedPhysicsEnv(EnvBase):
    """N copies of one classic-control system stepped together (see the module docstring).

    Args:
        num_envs: number of copies; 1 gives an unbatched env (``batch_size=[]``) like ``GymEnv``.
        max_steps: the time limit (truncation, as gymnasium's ``TimeLimit``); ``None`` for none.
        device: where the tensors it returns live.
        seed: optional seed (see :meth:`set_seed`).
    """

    batch_locked = True
    _STEP_KEYS = ("observation", "step_count", "episode_reward", "done", "terminated", "truncated")
    state_dim: int  # the physical state's width
    action_shape: tuple = ()  # one copy's action shape
    env_id: str = "?"

    def __init__(self, num_envs: int = 1, *, max_steps: int | None = None, device=None, seed: int | None = None):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise ConfigError(f"max_steps must be a positive integer or None, got {max_steps!r}")
        batch_size = torch.Size([]) if num_envs == 1 else torch.Size([num_envs])
        super().__init__(device=device or "cpu", batch_size=batch_size)
        self.num_envs = num_envs
        self.max_steps = max_steps
        # numpy on CPU, torch elsewhere: the same equations in whichever is faster
        self._on_numpy = self.device.type == "cpu"
        # the mutable state lives in a plain namespace: EnvBase's __setattr__ is slow (docs/design.md)
        self._sim = SimpleNamespace()
        self._sim.columns = self._zeros(self.state_dim, num_envs, dtype="float64")  # one row per state variable
        self._sim.steps = self._zeros(num_envs, dtype="int64")  # steps of the current episodes
        self._sim.returns = self._zeros(num_envs, dtype="float32")  # their returns so far (RewardSum's float32 sum)
        shape = self.batch_size
        limit = max_steps if max_steps is not None else torch.iinfo(torch.int64).max
        self.observation_spec = Composite(
            observation=self.observation_spec_one(shape),
            step_count=Bounded(low=0, high=limit, shape=(*shape, 1), dtype=torch.int64, device=self.device),
            episode_reward=Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device),
            shape=shape,
        )
        self.action_spec = self.action_spec_one(shape)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device)
        self.done_spec = done_spec(shape, self.device)
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, ()).item())
        self.set_seed(seed)

    # what a subclass gives
    def physics(self, columns, action, xp):
        """``(next columns, reward [N], terminated [N])`` from ``columns [state_dim, N]`` and ``action``
        (``[N, *action_shape]``), in the array module ``xp``; ``terminated`` must be a new boolean array (it is
        handed out without a copy)."""
        raise NotImplementedError

    def observe(self, columns, xp):
        """The observation ``[N, obs_dim]`` (any float dtype) of ``columns``."""
        raise NotImplementedError

    def draw_reset(self, rng: np.random.Generator) -> np.ndarray:
        """One copy's new state (``[state_dim]``), drawn as gymnasium's ``reset`` draws it."""
        raise NotImplementedError

    def observation_spec_one(self, shape):
        raise NotImplementedError

    def action_spec_one(self, shape):
        raise NotImplementedError

    # the machinery
    @property
    def _xp(self):
        """The array module of the state: ``numpy`` on CPU, ``torch`` elsewhere (a property, so the env pickles)."""
        return np if self._on_numpy else torch

    def to(self, device):
        """The env on ``device``: only its own (the state lives there); make another env for another device."""
        if torch.device(device) != self.device:
            raise ValueError(
                f"{self.env_id}: this env keeps its state on {self.device}; make one on {device} "
                f"instead (make_env(..., device={str(device)!r}))"
            )
        return self

    def _zeros(self, *shape, dtype: str):
        if self._xp is np:
            return np.zeros(shape, dtype=dtype)
        return torch.zeros(shape, dtype=getattr(torch, dtype), device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        self._rngs = [np.random.default_rng(None if seed is None else seed + i) for i in range(self.num_envs)]
        # gymnasium's wrapper seeds by resetting: consume that draw, as GymEnv.set_seed does
        self._reset_rows(np.arange(self.num_envs))

    def _reset_rows(self, rows: np.ndarray) -> None:
        """New episodes for the copies ``rows`` (indices): gymnasium's start draw, step count and return 0."""
        if not len(rows):
            return
        draws = np.stack([self.draw_reset(self._rngs[i]) for i in rows], axis=1)
        index: np.ndarray | torch.Tensor = rows
        values: np.ndarray | torch.Tensor = draws
        if self._xp is torch:
            index, values = torch.as_tensor(rows, device=self.device), torch.as_tensor(draws, device=self.device)
        self._sim.columns[:, index] = values
        self._sim.steps[index] = 0
        self._sim.returns[rows] = 0

    def _tensor(self, array, dtype: torch.dtype, shape, fresh: bool = False) -> torch.Tensor:
        """A contiguous tensor that is never a view of the env's state, from a numpy array or a tensor
        (``fresh``: ``array`` is a new array of the right dtype that nothing else holds, so it is not copied)."""
        if self._xp is np:
            out = array if fresh else np.array(array, dtype=_NUMPY[dtype], order="C")
            return torch.from_numpy(out).reshape(shape)
        if fresh:
            return array.reshape(shape)
        return array.to(dtype=dtype, memory_format=torch.contiguous_format, copy=True).reshape(shape)

    def _td(self, done, terminated, truncated) -> TensorDictBase:
        """What a step or a reset returns, from the current state."""
        flag = (*self.batch_size, 1)
        obs = self.observe(self._sim.columns, self._xp)
        return TensorDict._new_unsafe(
            source={
                "observation": self._tensor(obs, torch.float32, (*self.batch_size, obs.shape[-1])),
                "step_count": self._tensor(self._sim.steps, torch.int64, flag),
                "episode_reward": self._tensor(self._sim.returns, torch.float32, flag),
                "done": done,
                "terminated": terminated,
                "truncated": truncated,
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _falses(self) -> torch.Tensor:
        return torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None = None, keep_state: bool = False, **kwargs) -> TensorDictBase:
        """New episodes for the copies in ``"_reset"`` (all without it); ``env.reset(keep_state=True)`` starts
        none and returns the current state as the next step's root instead: how a run resumed from
        :meth:`load_env_state_dict` continues its episodes (``Collector.reset(keep_state=True)`` passes it on)."""
        if not keep_state:
            mask = None if tensordict is None else tensordict.get("_reset", None)
            rows = np.arange(self.num_envs) if mask is None else mask.reshape(self.num_envs).cpu().numpy().nonzero()[0]
            self._reset_rows(rows)
        return self._td(self._falses(), self._falses(), self._falses())

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().reshape(self.num_envs, *self.action_shape)
        if self._xp is np:
            action = action.cpu().numpy()
        columns, reward, terminated = self.physics(self._sim.columns, action, self._xp)
        if not bool(self._xp.isfinite(columns).all()):  # a NaN or inf action: refused before any policy sees it
            self._refuse_non_finite(
                self._tensor(columns.T, torch.float64, (self.num_envs, self.state_dim)), "after step"
            )
        self._sim.columns = columns
        reward = self._tensor(reward, torch.float32, (self.num_envs,))
        self._sim.steps = self._sim.steps + 1
        self._sim.returns = self._sim.returns + (reward.numpy() if self._xp is np else reward)
        flag = (*self.batch_size, 1)
        terminated = self._tensor(terminated, torch.bool, flag, fresh=True)
        truncated = (
            self._tensor(self._sim.steps >= self.max_steps, torch.bool, flag, fresh=True)
            if self.max_steps is not None
            else torch.zeros_like(terminated)
        )
        td = self._td(terminated | truncated, terminated, truncated)
        td._set_str("reward", reward.reshape(flag), validated=True, inplace=False, non_blocking=False)
        return td

    def step_and_maybe_reset(self, tensordict: TensorDictBase) -> tuple[TensorDictBase, TensorDictBase]:
        """Step, then TorchRL's ``step_mdp`` and the reset of the finished copies, in one trusted pass.

        Returns ``(tensordict with "next", the tensordict of the next step)`` as
        :meth:`EnvBase.step_and_maybe_reset` does for this env (tested, with other root keys and a preset
        ``"next"`` entry too), without its generic machinery: the next step's root keeps the input's other
        root keys (``step_mdp``'s ``keep_other``) and takes the env's keys from the new step or the reset.
        """
        if tensordict.device != self.device:
            tensordict = tensordict.to(self.device)
        preset = tensordict.get("next", None)
        next_td = self._step(tensordict)
        if preset is not None:  # entries a caller wrote into "next" before the step are kept, as EnvBase.step does
            next_td.update(preset.exclude(*next_td.keys()))
        tensordict.set("next", next_td)
        finished = next_td.get("done").reshape(self.num_envs).cpu().numpy().nonzero()[0]
        if len(finished):
            self._reset_rows(finished)
            # the copies still running are not done either, so every flag of the next step is False
            fresh = self._td(self._falses(), self._falses(), self._falses())
        else:
            fresh = next_td.select(*self._STEP_KEYS)
        root = tensordict.exclude("next")
        root.update(fresh)
        return tensordict, root

    @property
    def state(self) -> torch.Tensor:
        """The float64 physical state, ``[num_envs, state_dim]`` (a copy)."""
        return self._tensor(self._sim.columns.T, torch.float64, (self.num_envs, self.state_dim))

    def set_state(self, state: torch.Tensor) -> None:
        """Overwrite the physical state (for tests and for starting from chosen states); a non-finite one is
        refused, as is a step that makes one (a NaN action), so that no NaN or inf ever reaches a policy."""
        state = torch.as_tensor(state, dtype=torch.float64).reshape(self.num_envs, self.state_dim)
        if not bool(torch.isfinite(state).all()):
            self._refuse_non_finite(state, "given to set_state")
        columns = state.T.contiguous()
        self._sim.columns = columns.numpy().copy() if self._xp is np else columns.to(self.device, copy=True)

    def _refuse_non_finite(self, state: torch.Tensor, when: str) -> None:
        bad = (~torch.isfinite(state.cpu())).any(-1).nonzero().flatten().tolist()
        steps = self._tensor(self._sim.steps, torch.int64, (self.num_envs,)).cpu()[bad].tolist()
        raise ValueError(
            f"{self.env_id}: non-finite state {when} at step {steps} in sub-env {bad}: "
            f"{state.cpu()[bad].tolist()} (NaN/inf observations are never passed to a policy)"
        )

    def env_state_dict(self) -> dict:
        """What a resumed run needs: the physical state, step counts, returns (tensors) and every copy's reset RNG
        (NumPy's ``bit_generator.state`` of its PCG64: a dict of str and int). No NumPy object, so a checkpoint
        holding it loads with ``weights_only=True`` (:func:`pipeline.run.checkpoint.safe_load`)."""
        as_tensor = lambda a, dtype: self._tensor(a, dtype, (self.num_envs,))  # noqa: E731
        return {
            "state": self.state,
            "steps": as_tensor(self._sim.steps, torch.int64),
            "returns": as_tensor(self._sim.returns, torch.float32),
            "rngs": [g.bit_generator.state for g in self._rngs],
        }

    def load_env_state_dict(self, state: dict) -> None:
        """Restore :meth:`env_state_dict`'s output."""
        if not {"state", "steps", "returns", "rngs"} <= set(state):
            raise ConfigError(
                f"{self.env_id}: the saved env state has {sorted(state)}, not this version's "
                "state, steps, returns and rngs (a checkpoint of an earlier pipeline): start a new run"
            )
        self.set_state(state["state"])
        for name, dtype in (("steps", torch.int64), ("returns", torch.float32)):
            value = torch.as_tensor(state[name], dtype=dtype)
            setattr(self._sim, name, value.numpy().copy() if self._xp is np else value.to(self.device, copy=True))
        for g, s in zip(self._rngs, state["rngs"], strict=False):
            g.bit_generator.state = s
