"""The studies behind A2C's defaults: CartPole-v1's (time to a solved model under the early-stop protocol) and
Pendulum-v1's (``--study pendulum``: the 100-play test mean after the budget, a2c.ENV_DEFAULTS).

Protocol (as the main job runs it): greedy 20-episode evaluation every 10,000 frames off the clock, stop
after 3 in a row >= 475 (or at the 500,000-frame budget), then the 100-play test of the model at the stop;
"solved" = test mean >= 475. Every configuration runs on the same training seeds (default 200-209, which
no test and no benchmark uses). Frames to the stop do not depend on the machine's speed; seconds do, so
run it on a quiet machine. The runs are Ray tasks (``pipeline.run.parallel``: one per local core by default,
``--cpus N``, or a cluster's with ``--address``); each row is appended as it finishes, and a run whose row is there
is not run again (a killed study resumes).

    python benchmarks/study_a2c_defaults.py                    # writes docs/study_a2c/results.jsonl
    python benchmarks/study_a2c_defaults.py --report           # the tables from those results
    python benchmarks/study_a2c_defaults.py --study pendulum   # docs/study_a2c/pendulum.jsonl
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from pipeline.algos import a2c
from pipeline.run.parallel import recipe_job_of, run_jobs

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "study_a2c" / "results.jsonl"
PENDULUM_RESULTS = RESULTS.with_name("pendulum.jsonl")
WORK = Path(__file__).resolve().parents[1] / "runs" / "study_a2c_defaults"  # the runs' directories, resumable

# name -> the Config fields that differ from a2c.Config's (RMSprop's eps pinned: its default changed in issue 22)
CONFIGS = {
    "coursework-like: 32 envs, RMSprop 2e-3 linear": {"num_envs": 32, "steps": 5, "lr": 2e-3, "optim_eps": 1e-5},
    "64 envs, RMSprop 2e-3 linear": {"num_envs": 64, "steps": 5, "lr": 2e-3, "optim_eps": 1e-5},
    "64 envs, RMSprop 4e-3 linear": {"num_envs": 64, "steps": 5, "lr": 4e-3, "optim_eps": 1e-5},
    "128 envs, RMSprop 4e-3 linear": {"num_envs": 128, "steps": 5, "lr": 4e-3, "optim_eps": 1e-5},
    "32 envs, RMSprop 2e-3 linear, normalised advantages": {
        "num_envs": 32,
        "steps": 5,
        "lr": 2e-3,
        "normalize_advantage": True,
        "optim_eps": 1e-5,
    },
    "64 envs, RMSprop 4e-3 linear, normalised advantages": {
        "num_envs": 64,
        "steps": 5,
        "lr": 4e-3,
        "normalize_advantage": True,
        "optim_eps": 1e-5,
    },
    # issue 22: RMSprop's eps above the actor's per-parameter gradient (docs/benchmarks.md, A2C's stability)
    "64 envs, RMSprop 4e-3 eps 1e-3 linear": {"num_envs": 64, "steps": 5, "lr": 4e-3, "optim_eps": 1e-3},
    "64 envs, RMSprop 8e-3 eps 1e-3 linear": {"num_envs": 64, "steps": 5, "lr": 8e-3, "optim_eps": 1e-3},
    "64 envs, RMSprop 4e-3 eps 1e-4 linear": {"num_envs": 64, "steps": 5, "lr": 4e-3, "optim_eps": 1e-4},
    "128 envs, RMSprop 8e-3 eps 1e-3 linear": {"num_envs": 128, "steps": 5, "lr": 8e-3, "optim_eps": 1e-3},
    "64 envs, RMSprop 1.2e-2 eps 1e-3 linear": {"num_envs": 64, "steps": 5, "lr": 1.2e-2, "optim_eps": 1e-3},
    "64 envs, RMSprop 1.6e-2 eps 1e-3 linear": {"num_envs": 64, "steps": 5, "lr": 1.6e-2, "optim_eps": 1e-3},
    "64 envs, RMSprop 8e-3 eps 1e-3 constant": {"lr": 8e-3, "optim_eps": 1e-3, "lr_schedule": "constant"},
}


# Pendulum: overrides of a2c.config_for("Pendulum-v1") (64 envs x 8 steps, gamma 0.9, lambda 0.9, Adam, reward x 0.1)
PENDULUM = {
    "lr 1e-3, 1M frames, location unbounded": {"lr": 1e-3, "frames": 1_000_000, "loc_bound": None},
    "the same + normalised advantages, grad-norm 10": {
        "lr": 1e-3,
        "frames": 1_000_000,
        "loc_bound": None,
        "normalize_advantage": True,
        "max_grad_norm": 10.0,
    },
    "lr 1e-3, 3M frames (slower anneal), unbounded": {"lr": 1e-3, "frames": 3_000_000, "loc_bound": None},
    "lr 5e-4, 1M frames, unbounded": {"lr": 5e-4, "frames": 1_000_000, "loc_bound": None},
    "lr 1e-3, 1M frames, location bounded at 2.5": {"lr": 1e-3, "frames": 1_000_000, "loc_bound": 2.5},
    "lr 1e-3, 2M frames, bounded at 2.5 (the defaults)": {},
}
PENDULUM_SEEDS = {
    "the same + normalised advantages, grad-norm 10": [0],
    "lr 1e-3, 3M frames (slower anneal), unbounded": [0, 1],
    "lr 5e-4, 1M frames, unbounded": [2],
    "lr 1e-3, 2M frames, bounded at 2.5 (the defaults)": [0, 1],
}


def pendulum_config(name: str, seed: int, out: Path) -> a2c.Config:
    return a2c.config_for("Pendulum-v1", seed=seed, out=out, overwrite=True, progress=False, **PENDULUM[name])


def pendulum_row(name: str, seed: int, s: dict) -> dict:
    return {
        "config": name,
        "seed": seed,
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
        "last_eval": s["evaluations"][-1]["mean"],
        "test_mean": s["test"]["mean"],
    }


def report_pendulum(rows: list[dict]) -> None:
    print("| setting | seeds | last evaluation (20 episodes) | 100-play test mean | training s |")
    print("|---|---|---|---|---|")
    for name in PENDULUM:
        rs = sorted((r for r in rows if r["config"] == name), key=lambda r: r["seed"])
        if rs:
            cell = lambda key, fmt, rs=rs: " / ".join(format(r[key], fmt) for r in rs)  # noqa: E731
            print(
                f"| {name} | {cell('seed', 'd')} | {cell('last_eval', ',.0f')} | {cell('test_mean', ',.1f')} | "
                f"{cell('train_seconds', '.0f')} |"
            )


def cartpole_config(name: str, seed: int, out: Path) -> a2c.Config:
    return a2c.Config(seed=seed, out=out, overwrite=True, progress=False, **CONFIGS[name])


def cartpole_row(name: str, seed: int, s: dict) -> dict:
    return {
        "config": name,
        "seed": seed,
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
        "fps": s["frames"] / s["train_seconds"],
        "test_mean": s["test"]["mean"],
        "solved": s["test"]["mean"] >= 475.0,
        "stopped_early": s["frames"] < 500_000,
    }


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
        print(
            f"| {name} | {sum(r['solved'] for r in rs)}/{len(rs)} | {med:,.0f} | {max(frames) / med:.2f} | "
            f"{statistics.median(secs):.1f} | {max(secs):.1f} | {statistics.median(r['fps'] for r in rs):,.0f} |"
        )


def slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)[:60]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--study", choices=("cartpole", "pendulum"), default="cartpole")
    parser.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        default=None,
        help="default: 200-209 (cartpole); 0-2, fewer for some settings (pendulum)",
    )
    parser.add_argument("--configs", nargs="+", default=None, help="default: all of the study's")
    parser.add_argument("--cpus", type=int, default=None, help="runs at once here (default: all cores; 1: no Ray)")
    parser.add_argument("--address", default=None, help="an existing Ray cluster to run on")
    parser.add_argument("--report", action="store_true", help="only print the tables of the stored results")
    args = parser.parse_args()
    pendulum = args.study == "pendulum"
    configs, results = (PENDULUM, PENDULUM_RESULTS) if pendulum else (CONFIGS, RESULTS)
    names = args.configs or list(configs)
    if set(names) - set(configs):
        parser.error(f"--configs must be among {list(configs)}")
    seeds_of = (
        (lambda n: args.seeds or PENDULUM_SEEDS.get(n, [0, 1, 2]))
        if pendulum
        # noqa: E731
        else (lambda n: args.seeds or list(range(200, 210)))
    )
    done = [json.loads(line) for line in results.read_text().splitlines()] if results.exists() else []
    if not args.report:
        todo = [
            (n, s) for n in names for s in seeds_of(n) if not any(r["config"] == n and r["seed"] == s for r in done)
        ]
        results.parent.mkdir(parents=True, exist_ok=True)
        config_of, row_of = (pendulum_config, pendulum_row) if pendulum else (cartpole_config, cartpole_row)
        work = WORK / args.study
        keys = {f"{slug(n)}_seed{s}": (n, s) for n, s in todo}
        jobs = [recipe_job_of(k, "a2c_cartpole", config_of(n, s, work / "runs" / k)) for k, (n, s) in keys.items()]

        def append(job, summary):
            row = row_of(*keys[job.key], summary)
            with results.open("a") as out:
                out.write(json.dumps(row) + "\n")
            done.append(row)
            print(
                f"{row['config']} seed {row['seed']}: {row['frames']:,} frames, {row['train_seconds']:.1f} s, "
                f"test {row['test_mean']:.1f}",
                flush=True,
            )

        run_jobs(jobs, work / "results", cpus=args.cpus, address=args.address, on_result=append)
    (report_pendulum if pendulum else report)(done)


if __name__ == "__main__":
    main()
