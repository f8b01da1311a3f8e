"""Pendulum as a batched torch ``EnvBase``: gymnasium's equations, run for N pendulums at once.

Description:
    Swing a pendulum up and hold it upright with a bounded torque. The physics is gymnasium's
    ``PendulumEnv`` (g = 10, m = l = 1, dt = 0.05, the same clipping and order of operations, the
    torque term in float32 as gymnasium computes it), the state in float64 like gymnasium's.

Action Space:
    ``Bounded([-2, 2])`` of shape ``[1]``: the torque (clipped to the bounds, as gymnasium does).

Observation Space:
    ``observation``: float32 ``[cos(theta), sin(theta), theta_dot]``; ``step_count`` and ``episode_reward``
    (see :mod:`pipeline.envs.batched`).

Reward:
    ``-(angle_normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 torque^2)`` (gymnasium's), between about -16.3 and 0.

Episode End:
    Never terminated; truncated at ``max_steps`` (200 for Pendulum-v1, gymnasium's ``TimeLimit``).

Seeding:
    Sub-env ``i`` draws its starts ``(theta, theta_dot) ~ U([-pi, -1], [pi, 1])`` from
    ``np.random.default_rng(seed + i)``, as gymnasium's vector env does after ``reset(seed=seed)``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torchrl.data import Bounded

from pipeline.envs.batched import BatchedPhysicsEnv

GRAVITY = 10.0
MASS = 1.0
LENGTH = 1.0
DT = 0.05
MAX_SPEED = 8.0
MAX_TORQUE = 2.0
START_HIGH = np.array([math.pi, 1.0])


def angle_normalize(x, xp=np):
    """``((x + pi) mod 2 pi) - pi`` as numpy's ``%`` computes it (``fmod``, then ``+ 2 pi`` below 0), so
    numpy and torch give the same bits."""
    m = xp.fmod(x + math.pi, 2 * math.pi)
    return xp.where(m < 0, m + 2 * math.pi, m) - math.pi


def pendulum_step(columns, torque, xp=np):
    """One step of gymnasium's Pendulum for ``columns [2, N]`` (rows theta, theta_dot) and a float32
    ``torque [N]``. Returns ``(next columns, reward [N] float64)``."""
    th, thdot = columns
    u = xp.clip(torque, -MAX_TORQUE, MAX_TORQUE)  # float32, as gymnasium's np.clip of a float32 action
    costs = angle_normalize(th, xp) ** 2 + 0.1 * thdot**2 + 0.001 * (u**2)
    newthdot = thdot + (3 * GRAVITY / (2 * LENGTH) * xp.sin(th) + 3.0 / (MASS * LENGTH**2) * u) * DT
    newthdot = xp.clip(newthdot, -MAX_SPEED, MAX_SPEED)
    newth = th + newthdot * DT
    return xp.stack((newth, newthdot)), -costs


class PendulumEnv(BatchedPhysicsEnv):
    """Batched Pendulum (see the module docstring).

    Examples:
        >>> env = PendulumEnv(num_envs=4, seed=0)
        >>> env.rollout(3)["next", "reward"].shape
        torch.Size([4, 3, 1])
    """

    state_dim = 2
    action_shape = (1,)
    env_id = "Pendulum-v1"

    def __init__(self, num_envs: int = 1, *, max_steps: int | None = 200, device=None, seed: int | None = None):
        super().__init__(num_envs, max_steps=max_steps, device=device, seed=seed)

    def physics(self, columns, action, xp):
        nxt, reward = pendulum_step(columns, action[:, 0], xp)
        terminated = xp.zeros_like(reward, dtype=xp.bool_ if xp is np else torch.bool)
        return nxt, reward, terminated

    def observe(self, columns, xp):
        th, thdot = columns
        return xp.stack((xp.cos(th), xp.sin(th), thdot), -1)

    def draw_reset(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=-START_HIGH, high=START_HIGH)

    def observation_spec_one(self, shape):
        high = torch.tensor([1.0, 1.0, MAX_SPEED], dtype=torch.float32)
        return Bounded(
            low=-high.expand(*shape, 3),
            high=high.expand(*shape, 3),
            shape=(*shape, 3),
            dtype=torch.float32,
            device=self.device,
        )

    def action_spec_one(self, shape):
        return Bounded(low=-MAX_TORQUE, high=MAX_TORQUE, shape=(*shape, 1), dtype=torch.float32, device=self.device)
