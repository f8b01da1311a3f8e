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
    No transform on the hot path, a trusted ``step_and_maybe_reset`` and numpy physics on CPU: see
    :mod:`pipeline.envs.batched`.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torchrl.data import Bounded, Categorical

from pipeline.envs.batched import BatchedPhysicsEnv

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


class CartPoleEnv(BatchedPhysicsEnv):
    """Batched CartPole (see the module docstring).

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

    state_dim = 4

    def __init__(self, num_envs: int = 1, *, max_steps: int | None = 500, device=None, seed: int | None = None):
        self.env_id = {500: "CartPole-v1", 200: "CartPole-v0"}.get(max_steps or 0, "CartPole")
        super().__init__(num_envs, max_steps=max_steps, device=device, seed=seed)

    def physics(self, columns, action, xp):
        nxt, terminated = physics_step(columns, action, xp)
        return nxt, xp.ones_like(terminated, dtype=xp.float32), terminated

    def observe(self, columns, xp):
        return columns.T

    def draw_reset(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-RESET_BOUND, RESET_BOUND, size=(4,))

    def observation_spec_one(self, shape):
        high = torch.tensor([X_THRESHOLD * 2, torch.inf, THETA_THRESHOLD * 2, torch.inf], dtype=torch.float32)
        return Bounded(
            low=-high.expand(*shape, 4),
            high=high.expand(*shape, 4),
            shape=(*shape, 4),
            dtype=torch.float32,
            device=self.device,
        )

    def action_spec_one(self, shape):
        return Categorical(2, shape=shape, dtype=torch.int64, device=self.device)
