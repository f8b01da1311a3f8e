"""CartPole as a batched torch ``EnvBase``: gymnasium's equations, run for N carts at once.

Description:
    A pole on a cart; push the cart left or right to keep the pole up. The physics is
    gymnasium's ``CartPoleEnv`` (Euler integration, the same constants and thresholds),
    computed in float64 like gymnasium's state, with float32 observations like gymnasium's.

Action Space:
    ``Categorical(2)``: 0 pushes the cart left, 1 pushes it right.

Observation Space:
    ``observation``: float32 ``[x, x_dot, theta, theta_dot]``.

Reward:
    +1 for every step, the terminating one included (gymnasium's default).

Episode End:
    Terminated when ``|theta| > 12°`` or ``|x| > 2.4``. The time limit (500 for v1, 200 for
    v0) is a :class:`~torchrl.envs.StepCounter` added by :func:`pipeline.envs.make_env`.

Seeding:
    Sub-env ``i`` draws its resets from ``np.random.default_rng(seed + i)``, the generator
    gymnasium's vector env gives it after ``reset(seed=seed)``, and :meth:`set_seed` makes the
    seeding reset as gymnasium's wrapper does. So from the same seed, this env starts every
    episode where ``GymEnv``/gymnasium's vector env start it.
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


def cartpole_step(state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """One Euler step of gymnasium's CartPole for a batch: ``state [..., 4]``, ``action [...]``.

    Returns:
        the next state and a boolean ``terminated`` of shape ``[...]``.
    """
    x, x_dot, theta, theta_dot = state.unbind(-1)
    force = torch.where(action.bool(), FORCE_MAG, -FORCE_MAG).to(state.dtype)
    costheta = torch.cos(theta)
    sintheta = torch.sin(theta)
    temp = (force + POLE_MASS_LENGTH * theta_dot.square() * sintheta) / TOTAL_MASS
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        LENGTH * (4.0 / 3.0 - MASS_POLE * costheta.square() / TOTAL_MASS)
    )
    xacc = temp - POLE_MASS_LENGTH * thetaacc * costheta / TOTAL_MASS
    next_state = torch.stack(
        (x + TAU * x_dot, x_dot + TAU * xacc, theta + TAU * theta_dot, theta_dot + TAU * thetaacc),
        dim=-1,
    )
    nx, nth = next_state[..., 0], next_state[..., 2]
    terminated = (nx < -X_THRESHOLD) | (nx > X_THRESHOLD) | (nth < -THETA_THRESHOLD) | (nth > THETA_THRESHOLD)
    return next_state, terminated


class CartPoleEnv(EnvBase):
    """Batched CartPole in torch (see the module docstring).

    Args:
        num_envs: number of carts; 1 gives an unbatched env (``batch_size=[]``) like ``GymEnv``.
        device: where the state lives.
        seed: optional seed (see :meth:`set_seed`).

    Examples:
        >>> env = CartPoleEnv(num_envs=8, seed=0)
        >>> env.rollout(3).shape
        torch.Size([8, 3])
    """

    batch_locked = True

    def __init__(self, num_envs: int = 1, *, device=None, seed: int | None = None):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be a positive integer, got {num_envs!r}")
        batch_size = torch.Size([]) if num_envs == 1 else torch.Size([num_envs])
        super().__init__(device=device or "cpu", batch_size=batch_size)
        self.num_envs = num_envs
        self._state = torch.zeros(num_envs, 4, dtype=torch.float64, device=self.device)
        self._make_spec()
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, ()).item())
        self.set_seed(seed)

    def _make_spec(self) -> None:
        shape = self.batch_size
        high = torch.tensor([X_THRESHOLD * 2, torch.inf, THETA_THRESHOLD * 2, torch.inf], dtype=torch.float32)
        self.observation_spec = Composite(
            observation=Bounded(low=-high.expand(*shape, 4), high=high.expand(*shape, 4),
                                shape=(*shape, 4), dtype=torch.float32, device=self.device),
            shape=shape,
        )
        self.action_spec = Categorical(2, shape=shape, dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(*shape, 1), dtype=torch.float32, device=self.device)
        self.done_spec = done_spec(shape, self.device)

    def _set_seed(self, seed: int | None) -> None:
        self._rngs = [np.random.default_rng(None if seed is None else seed + i) for i in range(self.num_envs)]
        # gymnasium's wrapper seeds by resetting: consume that draw, as GymEnv.set_seed does
        self._reset_rows(torch.ones(self.num_envs, dtype=torch.bool))

    def _reset_rows(self, mask: torch.Tensor) -> None:
        rows = mask.nonzero().flatten().tolist()
        if not rows:
            return
        draws = np.stack([self._rngs[i].uniform(-RESET_BOUND, RESET_BOUND, size=(4,)) for i in rows])
        self._state[rows] = torch.as_tensor(draws, dtype=torch.float64, device=self.device)

    def _observation(self) -> torch.Tensor:
        return self._state.to(torch.float32).reshape(*self.batch_size, 4)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None:
            mask = torch.ones(self.num_envs, dtype=torch.bool)
        self._reset_rows(mask.reshape(self.num_envs).cpu())
        falses = torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)
        return TensorDict(
            observation=self._observation(), done=falses, terminated=falses.clone(),
            truncated=falses.clone(), batch_size=self.batch_size, device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_envs)
        self._state, terminated = cartpole_step(self._state, action)
        terminated = terminated.reshape(*self.batch_size, 1)
        return TensorDict(
            observation=self._observation(),
            reward=torch.ones(*self.batch_size, 1, dtype=torch.float32, device=self.device),
            done=terminated, terminated=terminated.clone(),
            truncated=torch.zeros_like(terminated),
            batch_size=self.batch_size, device=self.device,
        )

    @property
    def state(self) -> torch.Tensor:
        """The float64 physical state, ``[num_envs, 4]`` (a copy)."""
        return self._state.clone()

    def set_state(self, state: torch.Tensor) -> None:
        """Overwrite the physical state (for tests and for starting from chosen states)."""
        self._state = torch.as_tensor(state, dtype=torch.float64, device=self.device).reshape(self.num_envs, 4).clone()

    def env_state_dict(self) -> dict:
        """What a resumed run needs: the physical state and every copy's reset RNG state."""
        return {"state": self.state, "rngs": [g.bit_generator.state for g in self._rngs]}

    def load_env_state_dict(self, state: dict) -> None:
        """Restore :meth:`env_state_dict`'s output."""
        self.set_state(state["state"])
        for g, s in zip(self._rngs, state["rngs"]):
            g.bit_generator.state = s
