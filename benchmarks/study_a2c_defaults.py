"""The study behind A2C's CartPole-v1 defaults: time to a solved model under the early-stop protocol.

Protocol (as the main job runs it): greedy 20-episode evaluation every 10,000 frames off the clock, stop
after 3 in a row >= 475 (or at the 500,000-frame budget), then the 100-play test of the model at the stop;
"solved" = test mean >= 475. Every configuration runs on the same training seeds (default 200-209, which
no test and no benchmark uses). Frames to the stop do not depend on the machine's speed; seconds do, so
run it on a quiet machine, one worker per core at most (``--workers``).

    python benchmarks/study_a2c_defaults.py --workers 2        # writes docs/study_a2c/results.jsonl
    python benchmarks/study_a2c_defaults.py --report           # the tables from those results
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "study_a2c" / "results.jsonl"

# name -> the Config fields that differ from a2c.Config's
CONFIGS = {
    "coursework-like: 32 envs, RMSprop 2e-3 linear": {"num_envs": 32, "steps": 5, "lr": 2e-3},
    "64 envs, RMSprop 2e-3 linear": {"num_envs": 64, "steps": 5, "lr": 2e-3},
    "64 envs, RMSprop 4e-3 linear": {"num_envs": 64, "steps": 5, "lr": 4e-3},
    "128 envs, RMSprop 4e-3 linear": {"num_envs": 128, "steps": 5, "lr": 4e-3},
    "32 envs, RMSprop 2e-3 linear, normalised advantages": {"num_envs": 32, "steps": 5, "lr": 2e-3,
                                                            "normalize_advantage": True},
    "64 envs, RMSprop 4e-3 linear, normalised advantages": {"num_envs": 64, "steps": 5, "lr": 4e-3,
                                                            "normalize_advantage": True},
}


def run_one(name: str, seed: int) -> dict:
    import torch

    from pipeline.algos import a2c

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = a2c.Config(seed=seed, out=Path(tmp) / "run", progress=False, **CONFIGS[name])
        s = a2c.train(cfg).summary
    return {"config": name, "seed": seed, "frames": s["frames"], "train_seconds": s["train_seconds"],
            "fps": s["frames"] / s["train_seconds"], "test_mean": s["test"]["mean"],
            "solved": s["test"]["mean"] >= 475.0, "stopped_early": s["frames"] < 500_000}


def report(rows: list[dict]) -> None:
    print("| configuration | solved | median frames | max / median frames | median s | max s | median frames/s |")
    print("|---|---|---|---|---|---|---|")
    for name in CONFIGS:
        rs = [r for r in rows if r["config"] == name]
        if not rs:
            continue
        frames = [r["frames"] for r in rs]
        secs = [r["train_seconds"] for r in rs]
        med = statistics.median(frames)
        print(f"| {name} | {sum(r['solved'] for r in rs)}/{len(rs)} | {med:,.0f} | {max(frames) / med:.2f} | "
              f"{statistics.median(secs):.1f} | {max(secs):.1f} | {statistics.median(r['fps'] for r in rs):,.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(200, 210)))
    parser.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--report", action="store_true", help="only print the tables of the stored results")
    args = parser.parse_args()
    done = [json.loads(line) for line in RESULTS.read_text().splitlines()] if RESULTS.exists() else []
    if not args.report:
        todo = [(n, s) for n in args.configs for s in args.seeds
                if not any(r["config"] == n and r["seed"] == s for r in done)]
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        with ProcessPoolExecutor(args.workers) as pool, RESULTS.open("a") as out:
            for row in pool.map(run_one, *zip(*todo)) if todo else ():
                out.write(json.dumps(row) + "\n")
                out.flush()
                done.append(row)
                print(f"{row['config']} seed {row['seed']}: {row['frames']:,} frames, {row['train_seconds']:.1f} s, "
                      f"test {row['test_mean']:.1f}", flush=True)
    report(done)


if __name__ == "__main__":
    main()
