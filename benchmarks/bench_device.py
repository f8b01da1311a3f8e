"""Throughput on a device beside the CPU, one run: A2C's training frames/s (eager and ``--compile``), the fused maze
engine's env steps/s, and the Collector's frames/s over the torch CartPole with A2C's actor.

Every figure is measured on the CPU and on ``--device`` in the same run (the same code, sizes and seeds), so the
ratios compare. A2C runs ``recipes/a2c_cartpole.py`` as a command with ``--device`` (``pipeline.run.launch``),
no early stop and one evaluation at the end, and reports the run's own ``frames / train_seconds``; the engine is
``pipeline.tabular.engine.TabularEngine`` (Dyna-Q on a size-40 Prim's maze, 100 agents), compile time apart.

    python benchmarks/bench_device.py --device cuda            # needs a CUDA GPU; CPU beside it
    python benchmarks/bench_device.py --device cpu --quick     # the script itself, on any machine

Written on a machine without a GPU: it has run there only with ``--device cpu``; the figures on a GPU are to be
measured where one is lent (docs/benchmarks.md says which card gave each number).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch
from timing import collector_frames_per_second  # benchmarks/timing.py

from pipeline.algos import a2c
from pipeline.envs import make_env
from pipeline.run.launch import run_recipe


def a2c_fps(device: str, frames: int, num_envs: int, compile: bool, seed: int = 400) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = a2c.Config(
            seed=seed,
            frames=frames,
            num_envs=num_envs,
            early_stop=0,
            eval_every=0,
            test_episodes=20,
            compile=compile,
            device=device,
            out=Path(tmp) / "run",
            progress=False,
        )
        t = time.perf_counter()
        s = run_recipe("a2c_cartpole", cfg)
        wall = time.perf_counter() - t
    return {
        "what": f"A2C training, {num_envs} envs{' (compiled)' if compile else ''}",
        "device": device,
        "frames_per_second": s["frames"] / s["train_seconds"],
        "train_seconds": s["train_seconds"],
        "wall_seconds": wall,
        "test_mean": s["test"]["mean"],
        "compiled": s.get("compiled", compile),
    }


def collector_fps(device: str, num_envs: int, seconds: float) -> dict:
    from torchrl.collectors import Collector

    env = make_env("CartPole-v1", num_envs=num_envs, seed=0, device=device)
    actor, _ = a2c.make_models(env, a2c.Config(num_envs=num_envs), torch.device(device))
    collector = Collector(
        env,
        actor,
        frames_per_batch=num_envs * 5,
        total_frames=-1,
        device=device,
        auto_register_policy_transforms=False,
        track_traj_ids=False,
    )
    return {
        "what": f"Collector, A2C's actor, {num_envs} torch CartPoles",
        "device": device,
        "frames_per_second": collector_frames_per_second(collector, seconds),
    }


def engine_steps(device: str, size: int, calls: int) -> dict:
    from pipeline.envs.maze import MazeModel
    from pipeline.envs.maze.layout import prim_maze
    from pipeline.tabular.engine import TabularEngine
    from pipeline.tabular.mdp import FiniteMDP

    mdp = FiniteMDP.from_maze(MazeModel(prim_maze(size, seed=0)), 0.6, 10 * size * size)
    table = torch.full((mdp.num_states, 4), float(mdp.reward.max()), device=device)
    engine = TabularEngine(
        mdp, table, num_envs=100, alpha=0.1, gamma=0.99, planning=8, seed=0, steps_per_call=256, compile="on"
    )
    compile_s = engine.compile_now()
    frames, t = 0, time.perf_counter()
    for _ in range(calls):
        frames += int(engine.run_call()["frames"])
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    dt = time.perf_counter() - t
    return {
        "what": f"maze engine (Dyna-Q n=8, size {size}, 100 agents)",
        "device": device,
        "frames_per_second": frames / dt,
        "compile_seconds": compile_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--device", default="cuda", help="the device measured beside the CPU (cuda, cuda:1, mps)")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: checks that the script runs")
    parser.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    args = parser.parse_args()
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error(f"--device {args.device}: no CUDA device here (torch {torch.__version__}); try --device cpu")
    frames = 20_000 if args.quick else 300_000
    devices = ["cpu"] if args.device == "cpu" else ["cpu", args.device]
    rows = []
    for device in devices:
        for num_envs in (64,) if args.quick else (64, 1024):
            rows.append(collector_fps(device, num_envs, 1.0 if args.quick else 5.0))
            for compile in (False, True):
                rows.append(a2c_fps(device, frames, num_envs, compile))
        rows.append(engine_steps(device, 15 if args.quick else 40, 5 if args.quick else 50))
    name = torch.cuda.get_device_name() if any(d.startswith("cuda") for d in devices) else "none"
    print(f"GPU: {name}; torch {torch.__version__}")
    print("| what | device | frames/s | notes |")
    print("|---|---|---|---|")
    for r in rows:
        notes = ", ".join(
            f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}"
            for k, v in r.items()
            if k not in ("what", "device", "frames_per_second")
        )
        print(f"| {r['what']} | {r['device']} | {r['frames_per_second']:,.0f} | {notes} |")
    if args.out:
        args.out.write_text(json.dumps({"gpu": name, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
