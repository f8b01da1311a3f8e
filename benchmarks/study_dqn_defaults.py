"""The study behind DQN's defaults on CartPole-v1: for each setting, the greedy evaluations over the whole
100,000-frame budget (no early stop), read two ways: when the early stop would have fired (the first 3
evaluations in a row at 475 or more, and the training seconds to it), and whether the last model holds (its
100-play test at the budget: DQN's habit of forgetting, issue 34).

Protocol as the recipe's: greedy 20-episode evaluations every 10,000 frames off the clock (seeds 2,000,000+), the
100-play test on seeds 1,000,000+. Training seeds 400-404 by default: no test and no benchmark uses them
(``bench_dqn.py`` runs 300-309, the learning tests 100-109). Runs are Ray tasks (``pipeline.run.parallel``,
one per core; ``--cpus 1``: no Ray), each row appended as it finishes; a killed study resumes. Frames and
evaluations do not depend on the machine; seconds do (two runs share the 2 cores here).

    python benchmarks/study_dqn_defaults.py                   # writes docs/study_dqn/results.jsonl
    python benchmarks/study_dqn_defaults.py --report          # the table from those results
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from pipeline.algos import dqn
from pipeline.run.parallel import recipe_job_of, run_jobs

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "study_dqn" / "results.jsonl"
WORK = Path(__file__).resolve().parents[1] / "runs" / "study_dqn_defaults"
THRESHOLD, IN_A_ROW = 475.0, 3

# name -> dqn.Config's fields (the rows of issue 34's first round pin its defaults, so that they stay what they
# say when the defaults change; "the recipe's defaults" runs dqn.Config as it is)
FIRST_ROUND = {"hidden": (256, 256), "lr": 2.3e-3, "lr_schedule": "constant", "exploration_frames": 16_000}
CONFIGS = {
    "first round: 256x256, 32 steps of 256, target every 32, Adam 2.3e-3": FIRST_ROUND,
    "the same, lr linear to 0": {**FIRST_ROUND, "lr_schedule": "linear"},
    "lr linear, epsilon over 8,000 frames": {**FIRST_ROUND, "lr_schedule": "linear", "exploration_frames": 8_000},
    "64x64, lr linear": {**FIRST_ROUND, "hidden": (64, 64), "lr_schedule": "linear"},
    "16 steps of 256, target every 16, lr linear": {
        **FIRST_ROUND,
        "gradient_steps": 16,
        "target_update_interval": 16,
        "lr_schedule": "linear",
    },
    "soft target (tau 0.01), lr linear": {**FIRST_ROUND, "tau": 0.01, "lr_schedule": "linear"},
    "the recipe's defaults": {},
}


def config(name: str, seed: int, out: Path) -> dqn.Config:
    return dqn.Config(
        **CONFIGS[name],
        seed=seed,
        early_stop=0,
        out=out,
        overwrite=True,
        progress=False,
        device="cpu",
    )


def stop_of(evals: list[dict]) -> dict | None:
    """The evaluation at which the protocol's early stop would have fired (None: never in the budget)."""
    for i in range(IN_A_ROW - 1, len(evals)):
        if all(e["mean"] >= THRESHOLD for e in evals[i - IN_A_ROW + 1 : i + 1]):
            return evals[i]
    return None


def row_of(name: str, seed: int, s: dict) -> dict:
    evals = [{"frames": e["frames"], "mean": e["mean"], "seconds": e["seconds"]} for e in s["evaluations"]]
    stop = stop_of(evals)
    return {
        "config": name,
        "seed": seed,
        "evals": [round(e["mean"], 1) for e in evals],
        "stop_frames": stop and stop["frames"],
        "stop_seconds": stop and stop["seconds"],
        "train_seconds": s["train_seconds"],
        "last_test": s["test"]["mean"],
        "best_test": s["test_best"]["mean"],
    }


def report(rows: list[dict]) -> None:
    print(
        "| setting | seeds | would stop (3 in a row) | median frames to the stop | median s to the stop | "
        "last model solved (100-play test >= 475) | last model's tests |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in CONFIGS:
        rs = sorted((r for r in rows if r["config"] == name), key=lambda r: r["seed"])
        if not rs:
            continue
        stops = [r for r in rs if r["stop_frames"] is not None]
        frames = f"{statistics.median(r['stop_frames'] for r in stops):,.0f}" if stops else "-"
        secs = f"{statistics.median(r['stop_seconds'] for r in stops):.1f}" if stops else "-"
        held = sum(r["last_test"] >= THRESHOLD for r in rs)
        tests = ", ".join(f"{r['last_test']:.0f}" for r in rs)
        print(f"| {name} | {len(rs)} | {len(stops)}/{len(rs)} | {frames} | {secs} | {held}/{len(rs)} | {tests} |")


def slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)[:60]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(400, 405)))
    parser.add_argument("--configs", nargs="+", default=None, help="default: all of the study's")
    parser.add_argument("--cpus", type=int, default=None, help="runs at once here (default: all cores; 1: no Ray)")
    parser.add_argument("--report", action="store_true", help="only print the table of the stored results")
    args = parser.parse_args()
    names = args.configs or list(CONFIGS)
    if set(names) - set(CONFIGS):
        parser.error(f"--configs must be among {list(CONFIGS)}")
    done = [json.loads(line) for line in RESULTS.read_text().splitlines()] if RESULTS.exists() else []
    if not args.report:
        todo = [(n, s) for s in args.seeds for n in names if not any(r["config"] == n and r["seed"] == s for r in done)]
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        keys = {f"{slug(n)}_seed{s}": (n, s) for n, s in todo}
        jobs = [recipe_job_of(k, dqn.RECIPE, config(n, s, WORK / "runs" / k)) for k, (n, s) in keys.items()]

        def append(job, summary):
            row = row_of(*keys[job.key], summary)
            with RESULTS.open("a") as out:
                out.write(json.dumps(row) + "\n")
            done.append(row)
            print(f"{row['config']} seed {row['seed']}: {row['evals']} last {row['last_test']:.1f}", flush=True)

        run_jobs(jobs, WORK / "results", cpus=args.cpus, on_result=append)
    report(done)


if __name__ == "__main__":
    main()
