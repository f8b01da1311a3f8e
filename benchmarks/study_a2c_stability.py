"""Does A2C's *last* model stay solved? Configurations x budgets x seeds, with ``--early-stop 0``.

Every run is ``recipes/a2c_cartpole.py`` as a command (``pipeline.run.launch``): the configuration's fields,
``--frames`` one of the budgets, no early stop, evaluations every 10,000 frames, then the 100-play test of the
last model (seeds 1,000,000+). The aim (issue 22): the last model's test mean >= 475 on at least 9 of 10 seeds
at each budget of 100k, 200k, 500k and 1M frames. The runs are Ray tasks (``pipeline.run.parallel``: every local
core by default, ``--cpus``, a cluster with ``--address``); each result is appended to
``docs/study_a2c/stability.jsonl`` as it finishes, and a run already there is not run again (a killed study
resumes). Training seeds 100-109: no test uses them.

    python benchmarks/study_a2c_stability.py                          # the defaults, 10 seeds x 4 budgets
    python benchmarks/study_a2c_stability.py --configs "earlier defaults" --budgets 100000 200000 --seeds 100 101
    python benchmarks/study_a2c_stability.py --report                 # the table of the stored results
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from pipeline.algos import a2c
from pipeline.run.parallel import recipe_job_of, run_jobs

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "study_a2c" / "stability.jsonl"
WORK = ROOT / "runs" / "study_a2c_stability"
BUDGETS = (100_000, 200_000, 500_000, 1_000_000)
SEEDS = tuple(range(100, 110))

# name -> a2c.Config fields (beside seed, frames and the protocol); "defaults": a2c.Config's own. Every other
# configuration ran before lr_horizon existed (the rate annealed over the budget), hence lr_horizon 0.
CONFIGS: dict[str, dict] = {
    "earlier defaults (64 envs, RMSprop 4e-3 eps 1e-5 linear)": {
        "num_envs": 64,
        "steps": 5,
        "lr": 4e-3,
        "optim_eps": 1e-5,
        "reward_scale": 1.0,
        "lr_horizon": 0,
    },
    "RMSprop eps 1e-3, lr 4e-3": {"optim_eps": 1e-3, "lr": 4e-3, "lr_horizon": 0},
    "RMSprop eps 1e-3, lr 8e-3": {"optim_eps": 1e-3, "lr": 8e-3, "lr_horizon": 0},
    "RMSprop eps 1e-4, lr 4e-3": {"optim_eps": 1e-4, "lr": 4e-3, "lr_horizon": 0},
    "128 envs, RMSprop eps 1e-3, lr 8e-3": {"num_envs": 128, "optim_eps": 1e-3, "lr": 8e-3, "lr_horizon": 0},
    "RMSprop eps 1e-3, lr 1.2e-2": {"optim_eps": 1e-3, "lr": 1.2e-2, "lr_horizon": 0},
    "RMSprop eps 1e-3, lr 1.6e-2": {"optim_eps": 1e-3, "lr": 1.6e-2, "lr_horizon": 0},
    "RMSprop eps 1e-3, lr 8e-3 constant": {"optim_eps": 1e-3, "lr": 8e-3, "lr_schedule": "constant", "lr_horizon": 0},
    "RMSprop eps 1e-3, lr 1.2e-2 over the budget (the defaults before lr_horizon)": {"lr_horizon": 0},
    "128 envs x 4 steps (bench_a2c's fastest screen)": {"num_envs": 128, "steps": 4},
    "defaults": {},
}


def run_config(name: str, seed: int, frames: int) -> a2c.Config:
    out = WORK / "runs" / f"{slug(name)}_f{frames}_s{seed}"
    return a2c.Config(seed=seed, frames=frames, early_stop=0, out=out, overwrite=True, progress=False, **CONFIGS[name])


def slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)[:40]


def row_of(name: str, seed: int, frames: int, s: dict) -> dict:
    evals = s["evaluations"]
    return {
        "config": name,
        "budget": frames,
        "seed": seed,
        "frames": s["frames"],
        "train_seconds": s["train_seconds"],
        "test_mean": s["test"]["mean"],
        "test_best": s["test_best"]["mean"],
        "solved": s["test"]["mean"] >= 475.0,
        "last_evals": [e["mean"] for e in evals[-5:]],
        "first_475": next((e["frames"] for e in evals if e["mean"] >= 475), None),
    }


def report(rows: list[dict], names) -> None:
    print("| configuration | budget | last model >= 475 | test means (seeds in order) | min | median train s |")
    print("|---|---|---|---|---|---|")
    for name in names:
        for budget in BUDGETS:
            rs = sorted((r for r in rows if r["config"] == name and r["budget"] == budget), key=lambda r: r["seed"])
            if not rs:
                continue
            tests = [r["test_mean"] for r in rs]
            cells = ", ".join(f"{t:.0f}" for t in tests)
            print(
                f"| {name} | {budget:,} | **{sum(r['solved'] for r in rs)}/{len(rs)}** | {cells} | {min(tests):.1f} | "
                f"{statistics.median(r['train_seconds'] for r in rs):.1f} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--configs", nargs="+", default=None, help=f"default: all of {list(CONFIGS)}")
    parser.add_argument("--budgets", type=int, nargs="+", default=list(BUDGETS))
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--cpus", type=int, default=None, help="runs at once on this machine (default: all cores)")
    parser.add_argument("--address", default=None, help="an existing Ray cluster to run on")
    parser.add_argument("--results", type=Path, default=RESULTS)
    parser.add_argument("--report", action="store_true", help="only print the table of the stored results")
    args = parser.parse_args()
    names = args.configs or list(CONFIGS)
    if set(names) - set(CONFIGS):
        parser.error(f"--configs must be among {list(CONFIGS)}")
    rows = [json.loads(line) for line in args.results.read_text().splitlines()] if args.results.exists() else []
    if not args.report:
        have = {(r["config"], r["budget"], r["seed"]) for r in rows}
        todo = [(n, b, s) for n in names for b in args.budgets for s in args.seeds if (n, b, s) not in have]
        # the longest runs first, so that the cores stay busy to the end
        todo.sort(key=lambda t: -t[1])
        jobs = {f"{slug(n)}_f{b}_s{s}": (n, b, s) for n, b, s in todo}
        args.results.parent.mkdir(parents=True, exist_ok=True)

        appended = set()

        def append(key, summary):
            name, budget, seed = jobs[key]
            row = row_of(name, seed, budget, summary)
            with args.results.open("a") as f:
                f.write(json.dumps(row) + "\n")
            rows.append(row)
            appended.add(key)
            print(
                f"{row['config']} budget {row['budget']:,} seed {row['seed']}: test {row['test_mean']:.1f}", flush=True
            )

        done = run_jobs(
            [recipe_job_of(key, "a2c_cartpole", run_config(n, s, b)) for key, (n, b, s) in jobs.items()],
            WORK / "results",
            cpus=args.cpus,
            address=args.address,
            on_result=lambda job, summary: append(job.key, summary),
        )
        for key, summary in done.items():  # finished before a kill, but not yet in the results file
            if key not in appended:
                append(key, summary)
    report(rows, names)


if __name__ == "__main__":
    main()
