"""Foundation benchmarks: vectorised `evaluate` against a plain gymnasium loop, and Collector
throughput of `make_env` per backend against gymnasium's numpy vector env stepped bare.

    python benchmarks/bench_evaluation.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch
from timing import collector_frames_per_second  # benchmarks/timing.py
from torchrl.collectors import Collector

from pipeline.analysis.evaluation import evaluate
from pipeline.envs import make_env
from pipeline.modules.policies import cartpole_policy


def lecture_heuristic(obs):
    x, x_dot, theta, theta_dot = obs
    return 1 if theta + 0.5 * theta_dot > 0.0 else 0


def plain_loop(episodes: int, seed: int) -> np.ndarray:
    """The lecture's evaluate_policy: one gymnasium env, one episode after another."""
    env = gym.make("CartPole-v1")
    returns = []
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        obs, _ = env.reset()
        total = 0.0
        while True:
            obs, reward, terminated, truncated, _ = env.step(lecture_heuristic(obs))
            total += reward
            if terminated or truncated:
                break
        returns.append(total)
    env.close()
    return np.array(returns)


def bench_evaluate(episodes: int = 1000, seed: int = 0) -> None:
    policy = cartpole_policy("angle_velocity")
    evaluate("CartPole-v1", policy, 10, seed)  # warm-up
    rows = []
    t = time.perf_counter()
    ref = plain_loop(episodes, seed)
    t_plain = time.perf_counter() - t
    for backend in ("torch", "gym"):
        t = time.perf_counter()
        out = evaluate("CartPole-v1", policy, episodes, seed, backend=backend)
        rows.append((backend, time.perf_counter() - t, out["returns"].numpy()))
    print(f"## evaluate: {episodes} CartPole-v1 episodes of the lecture heuristic")
    print(f"plain gymnasium loop: {t_plain:.2f} s ({ref.sum() / t_plain:,.0f} steps/s), mean return {ref.mean():.1f}")
    for backend, dt, returns in rows:
        same = np.array_equal(returns, ref)
        print(
            f"evaluate backend={backend}: {dt:.2f} s, {t_plain / dt:.1f}x the plain loop, "
            f"returns identical to the plain loop: {same}"
        )


def bare_vector_env(n: int, seconds: float = 1.5) -> float:
    env = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=0)
    steps, t = 0, time.perf_counter()
    while time.perf_counter() - t < seconds:
        action = (obs[:, 2] + 0.5 * obs[:, 3] > 0).astype(np.int64)
        obs, *_ = env.step(action)
        steps += n
    env.close()
    return steps / (time.perf_counter() - t)


def collector_speed(n: int, backend: str, seconds: float = 1.5) -> float:
    env = make_env("CartPole-v1", num_envs=n, seed=0, backend=backend)
    fpb = n * max(1, 1000 // n) if n < 1000 else n
    collector = Collector(
        env,
        cartpole_policy("angle_velocity"),
        frames_per_batch=fpb,
        total_frames=-1,
        auto_register_policy_transforms=False,
    )
    return collector_frames_per_second(collector, seconds)


def bench_collector(sizes=(1, 8, 64, 256)) -> None:
    print("\n## Collector over make_env, lecture heuristic, frames/s (ratio to bare numpy vector env)")
    print("| N | numpy CartPoleVectorEnv bare | torch backend | gym backend |")
    print("|---|---|---|---|")
    for n in sizes:
        bare = bare_vector_env(n)
        cells = []
        for backend in ("torch", "gym"):
            fps = collector_speed(n, backend)
            cells.append(f"{fps:,.0f} ({fps / bare:.2f})")
        print(f"| {n} | {bare:,.0f} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    torch.set_num_threads(1)
    bench_evaluate()
    bench_collector()
