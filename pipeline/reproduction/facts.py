"""What the documents state about their environments, their tools and their own arithmetic, measured without training:
CartPole's spaces, limits and dynamics read from gymnasium itself (a step from a set state), the share of greedy
actions our epsilon-greedy takes, the time to generate a size-500 maze, and sums the documents make of their own
numbers. :func:`fact_measurements` returns them keyed as the rows' ``measure`` (``env/CartPole-v1/angle_deg``...).

    >>> cartpole_facts("CartPole-v0")["max_episode_steps"], cartpole_facts("CartPole-v1")["angle_deg"]
    (200, 12.0)
"""

from __future__ import annotations

import math
import re
import time
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from scipy.stats import binomtest
from tensordict import TensorDict
from torchrl.data import Categorical

from pipeline.modules.exploration import EpsilonGreedy
from pipeline.reproduction.coverage import source

ENV_IDS = ("CartPole-v0", "CartPole-v1")


def _make(env_id: str) -> Any:  # CartPoleEnv under its wrappers: its own attributes are read
    with warnings.catch_warnings():  # CartPole-v0 is out of date, and here on purpose: the documents name it
        warnings.simplefilter("ignore", DeprecationWarning)
        return gym.make(env_id)


def _terminates(env_id: str, state) -> bool:
    env = _make(env_id)
    env.reset(seed=0)
    env.unwrapped.state = np.array(state, dtype=np.float64)
    terminated = env.step(1)[2]
    env.close()
    return bool(terminated)


def cartpole_facts(env_id: str) -> dict:
    """CartPole's numbers as gymnasium has them, and what a step does: the reward, the push of action 0 (-1: to
    the left), which limits end an episode as terminated (the angle, the position) and whether the step limit does
    (it truncates)."""
    env = _make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    u.state = np.zeros(4)
    x_dot = env.step(0)[0][1]
    reward = env.step(1)[1]
    angle = math.degrees(u.theta_threshold_radians)
    terminations = sum(
        (
            _terminates(env_id, [0, 0, 1.05 * u.theta_threshold_radians, 0]),
            _terminates(env_id, [1.05 * u.x_threshold, 0, 0, 0]),
        )
    )
    limit_env = _make(env_id)
    limit_env.reset(seed=0)
    limit_env.unwrapped.state = np.zeros(4)
    terminated = truncated = False
    for _ in range(env.spec.max_episode_steps):
        limit_env.unwrapped.state = np.zeros(4)  # held upright: only the step limit can end it
        _, _, terminated, truncated, _ = limit_env.step(0)
    facts = {
        "actions": int(env.action_space.n),
        "obs_dim": int(env.observation_space.shape[0]),
        "angle_deg": round(angle, 9),
        "x_threshold": float(u.x_threshold),
        "max_episode_steps": int(env.spec.max_episode_steps),
        "reward_threshold": float(env.spec.reward_threshold),
        "reward": float(reward),
        "force": float(u.force_mag),
        "left": -1.0 if x_dot < 0 else 1.0,
        "terminations": terminations,
        "limit_truncates": 1.0 if truncated and not terminated else 0.0,
    }
    env.close()
    limit_env.close()
    return facts


def greedy_share(epsilon: float, draws: int = 100_000, seed: int = 0) -> dict:
    """The share of CartPole actions that are the base policy's own under our epsilon-greedy, with its 95% Wilson
    interval over ``draws`` independent draws."""
    torch.manual_seed(seed)
    explore = EpsilonGreedy(Categorical(2), epsilon)
    td = TensorDict({"action": torch.ones(draws, dtype=torch.int64)}, batch_size=[draws])
    kept = int((explore(td)["action"] == 1).sum())
    ci = binomtest(kept, draws).proportion_ci(0.95, method="wilson")
    return {"measured": kept / draws, "interval": [float(ci.low), float(ci.high)], "n": draws}


def maze_seconds(size: int = 500, seed: int = 0) -> float:
    """Seconds to generate and validate one maze of ``size``."""
    from pipeline.envs.maze.layout import prim_maze, validate_layout

    t0 = time.perf_counter()
    validate_layout(prim_maze(size, seed))
    return time.perf_counter() - t0


def lecture_overview() -> dict:
    """The lecture's "Next 70 Minutes": its experiments counted and their minutes summed, as it lists them."""
    listed = re.findall(r"^- exp\d\d.*\((\d+) min\)$", source("lecture"), flags=re.MULTILINE)
    return {"experiments": len(listed), "minutes": sum(int(m) for m in listed)}


def fact_measurements(document: str) -> dict[str, dict]:
    """Every measurement the facts' rows of ``document`` (``lecture`` or ``coursework``) name."""
    out: dict[str, dict] = {}
    for env_id in ENV_IDS:
        out.update({f"env/{env_id}/{k}": {"measured": v} for k, v in cartpole_facts(env_id).items()})
    if document == "lecture":
        out.update({f"greedy/{eps}": greedy_share(eps) for eps in (0.1, 0.01)})
        out.update({f"overview/{k}": {"measured": v} for k, v in lecture_overview().items()})
        out["returns/0.9/term3"] = {"measured": 0.9**3}
    else:
        out["maze/500/seconds"] = {"measured": maze_seconds(500)}
        out["maze/500/cells"] = {"measured": 500 * 500}
        out["fig3/grid"] = {"measured": 3 * 3 * 3 * 2}
        out["fig2.2/share"] = {"measured": 500 / 2000}
        out["fig6/updates"] = {"measured": 40_000 / 5}
    return out
