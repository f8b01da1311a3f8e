"""DQN on CartPole-v1: time to a solved model for this project's DQN (or Double DQN) and SB3's DQN, one protocol,
one run.

The protocol is ``bench_a2c.py``'s (its pieces imported from it): greedy evaluation of 20 episodes (seeds
2,000,000+) every 10,000 frames with the evaluation time off the clock; stop after 3 evaluations in a row at 475
or more (or at the budget, 100,000 frames for both); then the 100-play test (seeds 1,000,000+) of the model at
the stop, "solved" if its mean is 475 or more. Training seconds are the clock without evaluations. SB3's DQN runs
rl-baselines3-zoo's tuned CartPole-v1 hyperparameters (1 env, Adam 2.3e-3, batch 64, buffer 100k, learning starts
1,000, gamma 0.99, target update interval 10 env steps, train_freq 256, gradient_steps 128, epsilon 1 -> 0.04 over
8,000 frames: zoo's exploration_fraction 0.16 of its 50,000-frame budget, net [256, 256]); ours is
``python recipes/dqn_cartpole.py`` at its defaults (``--double`` for Double DQN). Both see the same training seeds
(default 300-309: no test and no study uses them). Needs ``pip install -e ".[bench]"``.

    python benchmarks/bench_dqn.py                          # 10 seeds, both peers (heavy: SB3 takes 25k steps/run)
    python benchmarks/bench_dqn.py --seeds 300 301 --only ours --double
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import torch
from bench_a2c import (  # benchmarks/
    learn_under_protocol,
    protocol,
    row_of,
    table,
)

from pipeline.algos import dqn
from pipeline.run.launch import run_recipe

BUDGET = 100_000
PEERS = ("ours", "sb3_dqn")


def run_sb3(seed: int) -> dict:
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_util import make_vec_env

    model = DQN(
        "MlpPolicy",
        make_vec_env("CartPole-v1", n_envs=1, seed=seed),
        learning_rate=2.3e-3,
        batch_size=64,
        buffer_size=100_000,
        learning_starts=1_000,
        gamma=0.99,
        target_update_interval=10,
        train_freq=256,
        gradient_steps=128,
        exploration_fraction=8_000 / BUDGET,
        exploration_final_eps=0.04,
        policy_kwargs={"net_arch": [256, 256]},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    return learn_under_protocol(model, BUDGET)


def run_ours(seed: int, out: Path, double: bool, fields: dict | None = None) -> dict:
    cfg = dqn.Config(**(fields or {}), double=double, frames=BUDGET, **protocol(seed, out))
    return row_of(run_recipe(dqn.RECIPE, cfg))  # the recipe as a command: its start-up is not in train_seconds


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(300, 310)))
    parser.add_argument("--only", choices=PEERS, nargs="+", default=list(PEERS))
    parser.add_argument("--double", action="store_true", help="ours: Double DQN")
    parser.add_argument("--json", type=Path, default=None, help="also write every run's figures here")
    parser.add_argument("--set", type=json.loads, default={}, help="ours: dqn.Config fields (JSON)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows: dict = {name: [] for name in args.only}
    print("| peer | seed | frames at the stop | training s | frames/s | 100-play test |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            for name in rows:
                if name == "ours":
                    r = run_ours(seed, Path(tmp) / f"s{seed}", args.double, args.set)
                else:
                    r = run_sb3(seed)
                rows[name].append({"seed": seed, **r})
                print(
                    f"| {name} | {seed} | {r['frames']:,} | {r['train_seconds']:.1f} | "
                    f"{r['frames'] / r['train_seconds']:,.0f} | {r['test_mean']:.1f} |",
                    flush=True,
                )
    table(rows, peers=("sb3_dqn",))
    if args.json:
        args.json.write_text(json.dumps({"double": args.double, "ours_with": args.set, "runs": rows}, indent=1))


if __name__ == "__main__":
    main()
