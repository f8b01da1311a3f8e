"""CartPole as a batched torch ``EnvBase``: gymnasium's equations, run for N carts at once.

Description:
    A pole on a cart; push the cart left or right to keep the pole up. The physics is
    gymnasium's ``CartPoleEnv`` (Euler integration, the same constants, thresholds and order of
    operations), computed in float64 like gymnasium's state, with float32 observations like gymnasium's.

Action Space:
    ``Categorical(2)``: 0 pushes the cart left, 1 pushes it right.

Observation Space:
    ``observation``: float32 ``[x, x_dot, theta, theta_dot]``; ``step_count`` (int64) and
    ``episode_reward`` (float32, the return so far), which TorchRL's ``StepCounter`` and ``RewardSum``
    would add: this env keeps them itself, so that its step needs no transform.

Reward:
    +1 for every step, the terminating one included (gymnasium's default).

Episode End:
    Terminated when ``|theta| > 12°`` or ``|x| > 2.4``; truncated at ``max_steps`` (500 for v1,
    200 for v0, as gymnasium's ``TimeLimit``; ``None``: never).

Seeding:
    Sub-env ``i`` draws its resets from ``np.random.default_rng(seed + i)``, the generator
    gymnasium's vector env gives it after ``reset(seed=seed)``, and :meth:`set_seed` makes the
    seeding reset as gymnasium's wrapper does. So from the same seed, this env starts every
    episode where ``GymEnv``/gymnasium's vector env start it.

Speed:
    :meth:`step_and_maybe_reset` (what TorchRL's ``Collector`` calls every step) is a trusted fast path:
    the step, TorchRL's ``step_mdp`` and the partial reset of the finished carts in one pass, with
    no transform, spec check or key search, equal to :class:`~torchrl.envs.EnvBase`'s generic path
    (tested). On CPU the state is a numpy array: at these sizes a numpy operation costs ~1.5 µs and
    a torch one ~7 µs, so the same equations run 3x faster; on other devices they run in torch.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from pipeline.run.errors import ConfigError
from pipeline.envs.specs import done_spec

GRAVITY = 9.8
MASS_CART = 1.0
MASS_POLE = 0.1
TOTAL_MASS = MASS_POLE + MASS_CART
LENGTH = 0.5  # half the pole's length
POLE_MASS_LENGTH = MASS_POLE * LENGTH
FORCE_MAG = 10.0
TAU = 0.02
THETA_THRESHOLD = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
RESET_BOUND = 0.05
TIME_LIMITS = {"CartPole-v0": 200, "CartPole-v1": 500}
REWARD_THRESHOLDS = {"CartPole-v0": 195.0, "CartPole-v1": 475.0}
_NUMPY = {torch.float32: np.float32, torch.float64: np.float64, torch.int64: np.int64, torch.bool: np.bool_}


def physics_step(columns, action, xp=np):
    """One Euler step of gymnasium's CartPole for a batch laid out as rows ``[x, x_dot, theta, theta_dot]``
    (``columns`` of shape ``[4, N]``), in ``xp`` (``numpy`` or ``torch``), gymnasium's order of operations.

    Returns:
        the next ``[4, N]`` state and a boolean ``terminated`` of shape ``[N]``.
    """
    x, x_dot, theta, theta_dot = columns
    force = action * (2 * FORCE_MAG) - FORCE_MAG  # +-10 exactly, as gymnasium's force_mag if action else -force_mag
    costheta = xp.cos(theta)
    sintheta = xp.sin(theta)
    temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / TOTAL_MASS)
    )
    xacc = temp - POLE_MASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    nxt = columns + TAU * xp.stack((x_dot, xacc, theta_dot, thetaacc))  # x + tau * x_dot, ... elementwise
    terminated = (abs(nxt[0]) > X_THRESHOLD) | (abs(nxt[2]) > THETA_THRESHOLD)
    return nxt, terminated


def cartpole_step(state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """One Euler step of gymnasium's CartPole for a batch: ``state [..., 4]``, ``action [...]``.

    Returns:
        the next state and a boolean ``terminated`` of shape ``[...]``.
    """
    shape = state.shape[:-1]
    columns = state.reshape(-1, 4).T
    nxt, terminated = physics_step(columns, action.reshape(-1).to(torch.int64), xp=torch)
    return nxt.T.reshape(*shape, 4), terminated.reshape(shape)


class CartPoleEnv(EnvBase):
    """Batched CartPole in torch (see the module docstring).

    Args:
        num_envs: number of carts; 1 gives an unbatched env (``batch_size=[]``) like ``GymEnv``.
        max_steps: the time limit (truncation); ``None`` for none.
        device: where the tensors it returns live.
        seed: optional seed (see :meth:`set_seed`).

    Examples:
        >>> env = CartPoleEnv(num_envs=8, seed=0)
        >>> env.rollout(3).shape
        torch.Size([8, 3])
    """

    batch_locked = True

    def __init__(self, num_envs: int = 1, *, max_steps: int | None = 500, device=None, seed: int | None = None):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
            raise ConfigError(f"max_steps must be a positive integer or None, got {max_steps!r}")
        batch_size = torch.Size([]) if num_envs == 1 else torch.Size([num_envs])
        super().__init__(device=device or "cpu", batch_size=batch_size)
        self.num_envs = num_envs
        self.max_steps = max_steps
        self.env_id = {500: "CartPole-v1", 200: "CartPole-v0"}.get(max_steps, "CartPole")
        # numpy on CPU, torch elsewhere: the same equations (physics_step) in whichever is faster
        self._xp = np if self.device.type == "cpu" else torch
        self._columns = self._zeros(4, num_envs, dtype="float64")  # rows x, x_dot, theta, theta_dot
        self._steps = self._zeros(num_envs, dtype="int64")  # steps of the current episode (reward is +1 each)
        self._make_spec()
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, ()).item())
        self.set_seed(seed)

    def _zeros(self, *shape, dtype: str):
        if self._xp is np:
            return np.zeros(shape, dtype=dtype)
        return torch.zeros(shape, dtype=getattr(torch, dtype), device=self.device)

    def _make_spec(self) -> None:
        shape = self.batch_size
        high = torch.tensor([X_THRESHOLD * 2, torch.inf, THETA_THRESHOLD * 2, torch.inf], dtype=torch.float32)
        limit = self.max_steps if self.max_steps is not None else torch.iinfo(torch.int64).max
        self.observation_spec = Composite(
            observation=Bounded(low=-high.expand(*shape, 4), high=high.expand(*shape, 4),
                                shape=(*shape, 4), dtype=torch.float32, device=self.device),
            step_count=Bounded(low=0, high=limit, shape=(*shape, 1), dtype=torch.int64, device=self.device),
            episode_reward=Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device),
            shape=shape,
        )
        self.action_spec = Categorical(2, shape=shape, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device)
        self.done_spec = done_spec(shape, self.device)

    def _set_seed(self, seed: int | None) -> None:
        self._rngs = [np.random.default_rng(None if seed is None else seed + i) for i in range(self.num_envs)]
        # gymnasium's wrapper seeds by resetting: consume that draw, as GymEnv.set_seed does
        self._reset_rows(np.arange(self.num_envs))

    def _reset_rows(self, rows: np.ndarray) -> None:
        """New episodes for the carts ``rows`` (indices): gymnasium's uniform start, step count 0."""
        if not len(rows):
            return
        draws = np.stack([self._rngs[i].uniform(-RESET_BOUND, RESET_BOUND, size=(4,)) for i in rows], axis=1)
        if self._xp is torch:
            rows = torch.as_tensor(rows, device=self.device)
            draws = torch.as_tensor(draws, device=self.device)
        self._columns[:, rows] = draws
        self._steps[rows] = 0

    def _tensor(self, array, dtype: torch.dtype, shape) -> torch.Tensor:
        """A new contiguous tensor (never a view of the env's state) from a numpy array or a tensor."""
        if self._xp is np:
            return torch.from_numpy(np.array(array, dtype=_NUMPY[dtype], order="C")).reshape(shape)
        return array.to(dtype=dtype, memory_format=torch.contiguous_format, copy=True).reshape(shape)

    def _observation_td(self, done, terminated, truncated) -> TensorDictBase:
        """What a step or a reset returns, from the current state."""
        flag = (*self.batch_size, 1)
        steps = self._tensor(self._steps, torch.int64, flag)
        return TensorDict._new_unsafe(source={
            "observation": self._tensor(self._columns.T, torch.float32, (*self.batch_size, 4)),
            "step_count": steps, "episode_reward": steps.to(torch.float32),
            "done": done, "terminated": terminated, "truncated": truncated,
        }, batch_size=self.batch_size, device=self.device)

    def _falses(self) -> torch.Tensor:
        return torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        rows = np.arange(self.num_envs) if mask is None else mask.reshape(self.num_envs).cpu().numpy().nonzero()[0]
        self._reset_rows(rows)
        return self._observation_td(self._falses(), self._falses(), self._falses())

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_envs)
        if self._xp is np:
            action = action.cpu().numpy()
        self._columns, terminated = physics_step(self._columns, action, self._xp)
        self._steps = self._steps + 1
        terminated = self._tensor(terminated, torch.bool, (*self.batch_size, 1))
        truncated = (self._tensor(self._steps >= self.max_steps, torch.bool, (*self.batch_size, 1))
                     if self.max_steps is not None else torch.zeros_like(terminated))
        td = self._observation_td(terminated | truncated, terminated, truncated)
        td._set_str("reward", torch.ones(*self.batch_size, 1, dtype=torch.float32, device=self.device),
                    validated=True, inplace=False, non_blocking=False)
        return td

    def step_and_maybe_reset(self, tensordict: TensorDictBase) -> tuple[TensorDictBase, TensorDictBase]:
        """Step, then TorchRL's ``step_mdp`` and the reset of the finished carts, in one trusted pass.

        Returns ``(tensordict with "next", the tensordict of the next step)`` exactly as
        :meth:`EnvBase.step_and_maybe_reset` does for this env (tested), without its generic machinery.
        """
        next_td = self._step(tensordict)
        tensordict.set("next", next_td)
        done = next_td.get("done")
        finished = done.reshape(self.num_envs).cpu().numpy().nonzero()[0]
        if len(finished):
            self._reset_rows(finished)
            # the carts still running are not done either, so every flag of the next step is False
            root = self._observation_td(self._falses(), self._falses(), self._falses())
        else:
            root = next_td.exclude("reward")
        root.set("action", tensordict.get("action"))
        return tensordict, root

    @property
    def state(self) -> torch.Tensor:
        """The float64 physical state, ``[num_envs, 4]`` (a copy)."""
        return self._tensor(self._columns.T, torch.float64, (self.num_envs, 4))

    def set_state(self, state: torch.Tensor) -> None:
        """Overwrite the physical state (for tests and for starting from chosen states); a non-finite one is
        refused, so that no NaN or inf ever reaches a policy (the physics keeps a finite state finite)."""
        state = torch.as_tensor(state, dtype=torch.float64).reshape(self.num_envs, 4)
        if not bool(torch.isfinite(state).all()):
            bad = (~torch.isfinite(state)).any(-1).nonzero().flatten().tolist()
            steps = self._tensor(self._steps, torch.int64, (self.num_envs,))[bad].tolist()
            raise ValueError(f"{self.env_id}: non-finite state at step {steps} in sub-env {bad}: {state[bad].tolist()} "
                             "(NaN/inf observations are never passed to a policy)")
        columns = state.T.contiguous()
        self._columns = columns.numpy().copy() if self._xp is np else columns.to(self.device)

    def env_state_dict(self) -> dict:
        """What a resumed run needs: the physical state, the step counts and every copy's reset RNG state."""
        steps = self._tensor(self._steps, torch.int64, (self.num_envs,))
        return {"state": self.state, "steps": steps, "rngs": [g.bit_generator.state for g in self._rngs]}

    def load_env_state_dict(self, state: dict) -> None:
        """Restore :meth:`env_state_dict`'s output."""
        self.set_state(state["state"])
        steps = torch.as_tensor(state["steps"], dtype=torch.int64)
        self._steps = steps.numpy().copy() if self._xp is np else steps.to(self.device)
        for g, s in zip(self._rngs, state["rngs"]):
            g.bit_generator.state = s
