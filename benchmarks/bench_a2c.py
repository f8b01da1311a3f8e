"""A2C on CartPole-v1: time to a solved model for this project, SB3 A2C and SB3 PPO, one protocol, one run.

Protocol (all three): greedy evaluation of 20 episodes (seeds 2,000,000+) every 10,000 frames with the
evaluation time off the clock; stop after 3 evaluations in a row at 475 or more (or at the budget); then
the coursework report's 100-play test (seeds 1,000,000+) of the model at the stop, "solved" if its mean is
475 or more. Training seconds are the clock without evaluations. SB3 2.9.2 runs with the
rl-baselines3-zoo CartPole-v1 hyperparameters (A2C: 8 envs, 5 steps, RMSprop 7e-4, entropy 0, budget
500k; PPO: 8 envs, 32 steps, batch 256, 20 epochs, gamma 0.98, GAE 0.8, lr and clip range linear from
1e-3 and 0.2 over its 100k budget); ours is ``python recipes/a2c_cartpole.py`` at its defaults. Every
peer sees the same training seeds (default 300-309: no test and no study uses them).

Then: training throughput (frames / training second, each run's own), and the Collector's frames/s on
the torch CartPole at 1, 8, 64 and 256 envs (the lecture heuristic, and A2C's actor). Needs
``pip install -e ".[bench]"``.

    python benchmarks/bench_a2c.py                     # 10 seeds, all peers (~20 min on 2 cores)
    python benchmarks/bench_a2c.py --seeds 300 301 --only ours
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from timing import collector_frames_per_second  # benchmarks/timing.py

from pipeline.algos import a2c
from pipeline.algos.protocol import EVAL_SEED, TEST_SEED
from pipeline.run.launch import run_recipe

THRESHOLD, EVERY, EVAL_EPISODES, IN_A_ROW, TEST_EPISODES = 475.0, 10_000, 20, 3, 100
PEERS = ("ours", "sb3_a2c", "sb3_ppo")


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


def learn_under_protocol(model, budget: int) -> dict:
    """Train an SB3 ``model`` for ``budget`` frames under the protocol (greedy evaluations off the clock every
    EVERY frames, the early stop), then its greedy test; returns the benchmark's row."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Protocol(BaseCallback):
        """Evaluations off the clock every EVERY frames, and the early stop."""

        def __init__(self):
            super().__init__()
            self.evals, self.off, self.next = [], 0.0, EVERY

        def _on_training_start(self):
            self.start = time.perf_counter()

        def _on_step(self):
            if self.num_timesteps < self.next:
                return True
            now = time.perf_counter()
            mean = greedy_returns(self.model, EVAL_EPISODES, EVAL_SEED).mean()
            self.off += time.perf_counter() - now
            self.evals.append({"frames": self.num_timesteps, "mean": float(mean)})
            self.next += EVERY
            return not (len(self.evals) >= IN_A_ROW and all(e["mean"] >= THRESHOLD for e in self.evals[-IN_A_ROW:]))

    cb = Protocol()
    t = time.perf_counter()
    model.learn(budget, callback=cb)
    train = time.perf_counter() - t - cb.off
    test = greedy_returns(model, TEST_EPISODES, TEST_SEED)
    return {
        "frames": int(model.num_timesteps),
        "train_seconds": train,
        "test_mean": float(test.mean()),
        "evals": cb.evals,
    }


def run_sb3(algo: str, seed: int) -> dict:
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.env_util import make_vec_env

    def linear(start):
        return lambda remaining: remaining * start

    env = make_vec_env("CartPole-v1", n_envs=8, seed=seed)
    if algo == "sb3_a2c":
        model, budget = A2C("MlpPolicy", env, ent_coef=0.0, seed=seed, device="cpu", verbose=0), 500_000
    else:
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=32,
            batch_size=256,
            gae_lambda=0.8,
            gamma=0.98,
            n_epochs=20,
            ent_coef=0.0,
            learning_rate=linear(1e-3),
            clip_range=linear(0.2),
            seed=seed,
            device="cpu",
            verbose=0,
        )
        budget = 100_000
    return learn_under_protocol(model, budget)


# the fields the protocol sets for every peer (--set may not change them)
PROTOCOL = (
    "seed",
    "eval_every",
    "eval_episodes",
    "early_stop",
    "test_episodes",
    "out",
    "overwrite",
    "progress",
    "device",
)


def protocol(seed: int, out: Path) -> dict:
    """The protocol's fields of our recipes' configs, as SB3's runs are held to them."""
    return dict(
        seed=seed,
        eval_every=EVERY,
        eval_episodes=EVAL_EPISODES,
        early_stop=IN_A_ROW,
        test_episodes=TEST_EPISODES,
        out=out,
        overwrite=True,
        progress=False,
        device="cpu",
    )


def row_of(s: dict) -> dict:
    """A benchmark row from a recipe's summary."""
    return {
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
        "test_mean": s["test"]["mean"],
        "evals": [{"frames": e["frames"], "mean": e["mean"]} for e in s["evaluations"]],
    }


def run_ours(seed: int, out: Path, fields: dict | None = None) -> dict:
    cfg = a2c.Config(**(fields or {}), **protocol(seed, out))
    return row_of(run_recipe("a2c_cartpole", cfg))  # the recipe as a command: its start-up is not in train_seconds


def collector_fps(num_envs: int, policy: str, seconds: float = 2.0, track_traj_ids: bool = True) -> float:
    """Frames/s of TorchRL's Collector over the torch CartPole (``make_env``), batches of ~1,000 frames
    (``track_traj_ids=False``: as A2C collects, without the Collector's per-step trajectory ids)."""
    from torchrl.collectors import Collector

    from pipeline.envs import make_env
    from pipeline.modules.actor_critic import make_actor_critic
    from pipeline.modules.policies import cartpole_policy

    env = make_env("CartPole-v1", num_envs=num_envs, seed=0)
    module = cartpole_policy("angle_velocity") if policy == "heuristic" else make_actor_critic(env)[0]
    fpb = num_envs * max(1, 1000 // num_envs)
    collector = Collector(
        env,
        module,
        frames_per_batch=fpb,
        total_frames=-1,
        device="cpu",
        auto_register_policy_transforms=False,
        track_traj_ids=track_traj_ids,
    )
    return collector_frames_per_second(collector, seconds)


def collector_floor(num_envs: int = 256, seconds: float = 2.0) -> float:
    """Frames/s of the Collector over an env that does no work at all (its step returns the same prebuilt
    TensorDicts) with a policy that does none either (a constant action): the Collector's own per-step cost,
    which bounds every env and policy stepped through it on this machine."""
    from tensordict.nn import TensorDictModule
    from torchrl.collectors import Collector

    from pipeline.envs.cartpole import CartPoleEnv

    class Idle(CartPoleEnv):
        def step_and_maybe_reset(self, tensordict):
            tensordict.set("next", self._next)
            return tensordict, self._root

    env = Idle(num_envs, seed=0)
    root = env.reset()
    env._next = root.clone().set("reward", torch.ones(num_envs, 1))
    env._root = root

    class Constant(torch.nn.Module):
        def forward(self, observation):
            return torch.zeros(observation.shape[:-1], dtype=torch.int64)

    collector = Collector(
        env,
        TensorDictModule(Constant(), ["observation"], ["action"]),
        frames_per_batch=num_envs * 3,
        total_frames=-1,
        device="cpu",
        auto_register_policy_transforms=False,
        track_traj_ids=False,
        trust_policy=True,
    )
    return collector_frames_per_second(collector, seconds)


def table(rows: dict, peers: tuple[str, ...] = ("sb3_a2c", "sb3_ppo")) -> None:
    """The benchmark's table (``rows``: each peer's runs), and ours against each of ``peers`` in time and frames/s."""
    print("\n| peer | solved | median training s | slowest s | slowest / median | median frames | median frames/s |")
    print("|---|---|---|---|---|---|---|")
    med = {}
    for name, rs in rows.items():
        if not rs:
            continue
        secs = [r["train_seconds"] for r in rs]
        med[name] = statistics.median(secs)
        fps = statistics.median(r["frames"] / r["train_seconds"] for r in rs)
        print(
            f"| {name} | {sum(r['test_mean'] >= THRESHOLD for r in rs)}/{len(rs)} | {med[name]:.1f} | "
            f"{max(secs):.1f} | {max(secs) / med[name]:.2f} | {statistics.median(r['frames'] for r in rs):,.0f} | "
            f"{fps:,.0f} |"
        )
    if "ours" in med:
        for peer in peers:
            if peer in med:
                ours = statistics.median(r["frames"] / r["train_seconds"] for r in rows["ours"])
                theirs = statistics.median(r["frames"] / r["train_seconds"] for r in rows[peer])
                print(
                    f"ours / {peer}: median training time {med['ours'] / med[peer]:.2f}, "
                    f"throughput {ours / theirs:.2f}x"
                )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(300, 310)))
    parser.add_argument("--only", choices=PEERS, nargs="+", default=list(PEERS))
    parser.add_argument("--no-collector", action="store_true", help="skip the Collector throughput table")
    parser.add_argument("--only-collector", action="store_true", help="only the Collector throughput table")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's figures here")
    parser.add_argument("--set", type=json.loads, default={}, help="ours: a2c.Config fields (JSON)")
    args = parser.parse_args()
    known = {f.name for f in dataclasses.fields(a2c.Config)} - set(PROTOCOL)
    if not isinstance(args.set, dict) or set(args.set) - known:
        bad = args.set if not isinstance(args.set, dict) else sorted(set(args.set) - known)
        parser.error(f"--set must be a JSON object of a2c.Config fields but the protocol's {PROTOCOL}, got {bad}")
    if args.set:
        print(f"ours with {json.dumps(args.set)} (the SB3 peers are unchanged)\n")
    torch.set_num_threads(1)
    rows = {name: [] for name in args.only} if not args.only_collector else {}
    if rows:
        print("| peer | seed | frames at the stop | training s | frames/s | 100-play test |")
        print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds if rows else ():
            for name in rows:
                r = run_ours(seed, Path(tmp) / f"s{seed}", args.set) if name == "ours" else run_sb3(name, seed)
                rows[name].append({"seed": seed, **r})
                print(
                    f"| {name} | {seed} | {r['frames']:,} | {r['train_seconds']:.1f} | "
                    f"{r['frames'] / r['train_seconds']:,.0f} | {r['test_mean']:.1f} |",
                    flush=True,
                )
    if rows:
        table(rows)
    if args.json:
        args.json.write_text(json.dumps({"ours_with": args.set, "runs": rows}, indent=1))
    if args.no_collector:
        return
    print("\n| envs | heuristic, Collector defaults | heuristic, no trajectory ids | A2C actor, no trajectory ids |")
    print("|---|---|---|---|")
    for n in (1, 8, 64, 256):
        print(
            f"| {n} | {collector_fps(n, 'heuristic'):,.0f} | "
            f"{collector_fps(n, 'heuristic', track_traj_ids=False):,.0f} | "
            f"{collector_fps(n, 'actor', track_traj_ids=False):,.0f} |",
            flush=True,
        )
    print(
        "\nthe Collector's own floor at 256 envs (an env and a policy that do nothing): "
        f"{collector_floor():,.0f} frames/s"
    )


if __name__ == "__main__":
    main()
