"""A2C on CartPole-v1: this project's recipe against Stable-Baselines3's A2C, one protocol.

Protocol (both): a 500k-frame budget, greedy evaluation of 20 episodes every 5,000 frames
(evaluation time off the clock), then the coursework report's 100-play test of the model at the end.
SB3 runs with the rl-baselines3-zoo CartPole-v1 hyperparameters (8 envs, RMSprop 7e-4,
5 steps, the rest SB3's defaults). Needs `pip install -e ".[bench]"`.

    python benchmarks/bench_a2c.py --seeds 5
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from pipeline.algos import a2c
from pipeline.algos.protocol import EVAL_SEED, TEST_SEED

THRESHOLD, BUDGET, EVERY, EVAL_EPISODES = 475.0, 500_000, 5_000, 20


def greedy_returns(model, episodes: int, seed: int) -> np.ndarray:
    """SB3 model, greedy, on gymnasium envs; episode i reset like ours (seed + i, then reset())."""
    envs = [gym.make("CartPole-v1") for _ in range(episodes)]
    obs = []
    for i, e in enumerate(envs):
        e.reset(seed=seed + i)
        obs.append(e.reset()[0])
    obs = np.stack(obs)
    returns, alive = np.zeros(episodes), np.ones(episodes, bool)
    while alive.any():
        actions, _ = model.predict(obs, deterministic=True)
        for i in np.flatnonzero(alive):
            o, r, term, trunc, _ = envs[i].step(int(actions[i]))
            obs[i], returns[i] = o, returns[i] + r
            alive[i] = not (term or trunc)
    return returns


def solve_points(evals):
    first = next((e for e in evals if e[2] >= THRESHOLD), None)
    stable = next((e for i, e in enumerate(evals) if all(x[2] >= THRESHOLD for x in evals[i:])), None)
    return first, stable


def run_sb3(seed: int) -> dict:
    from stable_baselines3 import A2C
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    class Clocked(BaseCallback):
        def __init__(self):
            super().__init__()
            self.evals, self.off, self.next = [], 0.0, EVERY

        def _on_training_start(self):
            self.start = time.perf_counter()

        def _on_step(self):
            if self.num_timesteps >= self.next:
                now = time.perf_counter()
                clock = now - self.start - self.off  # training time so far
                mean = greedy_returns(self.model, EVAL_EPISODES, EVAL_SEED).mean()
                self.off += time.perf_counter() - now
                self.evals.append((self.num_timesteps, clock, mean))
                self.next += EVERY
            return True

    env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
    model = A2C("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
    cb = Clocked()
    t = time.perf_counter()
    model.learn(BUDGET, callback=cb)
    train = time.perf_counter() - t - cb.off
    test = greedy_returns(model, 100, TEST_SEED)
    return {"evals": cb.evals, "train_seconds": train, "test_mean": float(test.mean()), "fps": BUDGET / train}


def run_ours(seed: int, out: Path) -> dict:
    cfg = a2c.Config(seed=seed, frames=BUDGET, eval_every=EVERY, eval_episodes=EVAL_EPISODES,
                              early_stop=0, out=out, overwrite=True, progress=False)
    s = a2c.train(cfg).summary
    evals = [(e["frames"], e["seconds"], e["mean"]) for e in s["evaluations"]]
    return {"evals": evals, "train_seconds": s["train_seconds"], "test_mean": s["test"]["mean"],
            "fps": s["frames"] / s["train_seconds"]}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--only", choices=("ours", "sb3"), default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {"ours": [], "sb3": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            for name in ("ours", "sb3"):
                if args.only and name != args.only:
                    continue
                r = run_ours(seed, Path(tmp) / f"s{seed}") if name == "ours" else run_sb3(seed)
                first, stable = solve_points(r["evals"])
                rows[name].append((seed, first, stable, r))
                fmt = lambda e: f"{e[0]:>7,} fr / {e[1]:5.1f} s" if e else "          never"  # noqa: E731
                print(f"| {name} | {seed} | {fmt(first)} | {fmt(stable)} | {r['test_mean']:.1f} | "
                      f"{r['train_seconds']:.1f} | {r['fps']:,.0f} |", flush=True)
    print("\n| peer | seeds stable | median s to first solve | median s to stable solve | median final test | median frames/s |")
    print("|---|---|---|---|---|---|")
    med = {}
    for name, rs in rows.items():
        if not rs:
            continue
        stable_s = [s[1] for _, _, s, _ in rs if s]
        first_s = [f[1] for _, f, _, _ in rs if f]
        # a seed that never stabilises counts as the whole budget's time (a lower bound for it)
        stable_all = [s[1] if s else r["train_seconds"] for _, _, s, r in rs]
        med[name] = statistics.median(stable_all)
        print(f"| {name} | {len(stable_s)}/{len(rs)} | {statistics.median(first_s) if first_s else float('nan'):.1f} | "
              f"{med[name]:.1f} | {statistics.median(r['test_mean'] for *_, r in rs):.1f} | "
              f"{statistics.median(r['fps'] for *_, r in rs):,.0f} |")
    if len(med) == 2:
        print(f"\nmedian wall time to the stable solve, ours / SB3: {med['ours'] / med['sb3']:.2f}")


if __name__ == "__main__":
    main()
