"""Task 3's hyperparameter study, reproducibly: a grid of A2C configurations x seeds on Ray Tune.

Every trial runs ``recipes/a2c_cartpole.py`` as a command with the trial's config (``pipeline.run.launch``: the
one definition of the A2C chain); its run directory (TensorBoard events, checkpoint, summary) lives under the
sweep's. Local by default (one trial per core);
``--address`` runs the same sweep on an existing Ray cluster. Needs ``pip install -e ".[sweep]"``.

    python recipes/a2c_sweep.py --quick                 # 3 tiny trials, a first try
    python recipes/a2c_sweep.py --seeds 3               # the report's 54-config grid, the project's A2C, 3 seeds
    python recipes/a2c_sweep.py --preset coursework     # the report's grid as it ran: its A2C, vector-step budgets
    python recipes/a2c_sweep.py --preset coursework --env-id CartPole-v0      # Task 4's CartPole-v0 model
    python recipes/a2c_sweep.py --resume runs/a2c_sweep/<stamp>   # finish an interrupted sweep

Selection rule (results.md, best_config.json): highest IQM over seeds of the final 100-play
test mean; ties broken by the higher lower end of its 95% interval over seeds, then by the
shorter mean wall time. Beside it, the coursework report's own (its Fig 5 sort: the longest budget, the widest
layer, the most envs, the highest rate, the lowest mean overall loss), which ``cross_eval.py --v0-sweep --v1-sweep``
uses by default as the report's Task 4 did.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch

from pipeline.algos import a2c
from pipeline.analysis.plots import band_plot, scatter_panels
from pipeline.analysis.stats import iqm, summarize
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.launch import run_recipe
from pipeline.run.parallel import StudyConfig, ray_session
from pipeline.run.rundir import save_figure, write_json, write_text

METRICS = (
    "test_mean",
    "mean_reward",
    "min_reward",
    "max_reward",
    "reward_variance",
    "mean_actor_loss",
    "mean_critic_loss",
    "mean_entropy_loss",
    "mean_overall_loss",
    "wall_time",
)
HYPERS = ("num_envs", "lr", "hidden", "episodes")
TRIAL_ROW = "trial.json"  # a finished trial's row of results.csv
# "episodes" is the grid's budget in the preset's unit: completed episodes for the project preset, vector steps
# (the coursework report's "No. of episodes": docs/reproduction/coursework.md) for the coursework preset
BUDGETS = {"project": (1000, 2000), "coursework": (50_000, 100_000)}
QUICK = {
    "project": {"num_envs": (4,), "lr": (0.002, 0.003, 0.004), "hidden": (16,), "episodes": (30,)},
    "coursework": {"num_envs": (6,), "lr": (0.002, 0.003, 0.004), "hidden": (32,), "episodes": (500,)},
}


@dataclass(frozen=True)
class Config(RunConfig, StudyConfig):
    """A2C hyperparameter sweep on Ray Tune (--cpus, --address and --resume as every study's: one trial per CPU;
    --resume finishes the sweep in that directory, with its stored grid, without rerunning finished trials)."""

    preset: Literal["project", "coursework"] = "project"
    """The A2C of every trial: project (the main job's optimiser, schedule and networks, one hidden layer of the grid's
    width) or coursework (the report's Task 3 A2C: recipes/a2c_cartpole.py --preset coursework)."""
    env_id: str = "CartPole-v1"
    """CartPole-v1, or CartPole-v0 for the coursework report's Task 4 model."""
    num_envs: tuple[int, ...] = (6, 12, 24)
    """Grid: parallel envs."""
    lr: tuple[float, ...] = (0.001, 0.002, 0.003)
    """Grid: learning rates."""
    hidden: tuple[int, ...] = (32, 64, 128)
    """Grid: width of the one hidden layer."""
    episodes: tuple[int, ...] | None = None
    """Grid: training budgets; project: completed episodes (default 1000 2000); coursework: vector steps, the report's
    unit (default 50000 100000, its Fig 3 "50000, 10000" read as 50,000 and 100,000: its best model's 100,000)."""
    seeds: int = 1
    """Repeats (training seeds) per configuration."""
    grid: str | None = None
    """A smaller grid as JSON, e.g. '{"num_envs": [6], "lr": [0.002], "hidden": [64], "episodes": [500]}'."""
    quick: bool = False
    """A tiny grid of 3 trials (tests, a first try)."""
    test_episodes: int = 100
    """The final test plays of every trial."""


def resolve_grid(cfg: Config) -> dict:
    if cfg.preset not in BUDGETS:
        raise ConfigError(f"--preset must be one of {tuple(BUDGETS)}, got {cfg.preset!r}")
    grid = {
        "num_envs": cfg.num_envs,
        "lr": cfg.lr,
        "hidden": cfg.hidden,
        "episodes": BUDGETS[cfg.preset] if cfg.episodes is None else cfg.episodes,
    }
    if cfg.quick:
        grid = dict(QUICK[cfg.preset])
    if cfg.grid:
        try:
            given = json.loads(cfg.grid)
        except json.JSONDecodeError as err:
            raise ConfigError(f"--grid is not valid JSON: {err}") from None
        unknown = set(given) - set(HYPERS)
        if unknown:
            raise ConfigError(f"--grid keys must be among {HYPERS}, got {sorted(unknown)}")
        grid.update({k: tuple(v) if isinstance(v, list) else (v,) for k, v in given.items()})
    for key, values in grid.items():
        if not values:
            raise ConfigError(f"grid {key} is empty")
    for combo in itertools.product(*grid.values()):  # refuse a bad value now, not inside a Ray worker
        params = dict(zip(grid, combo, strict=False), seed=cfg.seed)
        try:
            a2c.validate(trial_config(cfg, params, Path("."), cfg.test_episodes, cfg.device))
        except (TypeError, ValueError) as err:
            raise ConfigError(f"--grid {params}: {err}") from None
    return grid


def trial_config(cfg: Config, params: dict, trial_dir: Path, test_episodes: int, device: str) -> a2c.Config:
    """The A2C config of one trial: the preset's, with the grid's values; no early stop (a fixed budget)."""
    common = dict(
        num_envs=params["num_envs"],
        lr=params["lr"],
        hidden=(params["hidden"],),
        seed=params["seed"],
        early_stop=0,
        test_episodes=test_episodes,
        out=trial_dir,
        overwrite=True,
        progress=False,
        device=device,
    )
    if cfg.preset == "coursework":
        return a2c.config_for(cfg.env_id, "coursework", **common, vector_steps=params["episodes"])
    return a2c.config_for(
        cfg.env_id,
        **common,
        episodes=params["episodes"],
        frames=10**9,
        eval_every=max(1000, params["num_envs"] * 5 * 50),
    )


def trial_dir_of(sweep_dir: Path, params: dict) -> Path:
    return Path(sweep_dir) / "trials" / "_".join(f"{k}{params[k]}" for k in (*HYPERS, "seed"))


def run_trial(config: dict) -> None:
    """Ray Tune's trainable: one A2C run (the recipe as a command), its row written to ``trial.json`` and
    reported once at the end."""
    from ray import tune

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    params = config["params"]
    trial_dir = trial_dir_of(config["sweep_dir"], params)
    s = run_recipe(
        "a2c_cartpole",
        trial_config(Config(**config["sweep"]), params, trial_dir, config["test_episodes"], config["device"]),
    )
    row = {
        **{k: params[k] for k in (*HYPERS, "seed")},
        "trial_dir": str(trial_dir),
        "frames": s["frames"],
        "test_mean": s["test"]["mean"],
        "test_std": s["test"]["std"],
        "test_min": s["test"]["min"],
        "test_max": s["test"]["max"],
        "solved_plays": s["test"]["solved_plays"],
        **{k: s[k] for k in METRICS if k in s},
        "trial_seconds": time.perf_counter() - t0,
    }
    write_json(trial_dir / TRIAL_ROW, row)  # last: a trial with one is finished, and resume skips it
    tune.report(row)


def main(cfg: Config) -> dict:
    try:
        from ray import tune
    except ImportError:
        raise ConfigError('a2c_sweep needs Ray Tune: pip install -e ".[sweep]"') from None
    resuming = cfg.resume is not None
    if resuming:
        if not (Path(cfg.resume) / "config.json").exists():
            raise ConfigError(f"--resume {str(cfg.resume)!r} is not a sweep directory (no config.json)")
        stored = json.loads((Path(cfg.resume) / "config.json").read_text())["config"]
        fields = {f.name for f in dataclasses.fields(Config)}
        stored = {k: (tuple(v) if isinstance(v, list) else v) for k, v in stored.items() if k in fields}
        cfg = Config(**{**stored, "out": Path(cfg.resume), "resume": Path(cfg.resume), "overwrite": True})
    grid = resolve_grid(cfg)
    if cfg.seeds < 1 or cfg.test_episodes < 1 or (cfg.cpus is not None and cfg.cpus < 1):
        raise ConfigError(
            f"--seeds, --test-episodes and --cpus must be >= 1, got {cfg.seeds}, {cfg.test_episodes}, {cfg.cpus}"
        )
    run = start_run(cfg, "a2c_sweep")
    sweep_dir = run.dir.resolve()
    trials = [
        {**dict(zip(grid, combo, strict=False)), "seed": seed}
        for combo in itertools.product(*grid.values())
        for seed in range(cfg.seed, cfg.seed + cfg.seeds)
    ]
    # resume: the finished trials (their trial.json, plain JSON) are kept; Ray Tune's own pickled experiment
    # state is never restored, so a sweep directory from someone else cannot run code here
    todo = [p for p in trials if not (trial_dir_of(sweep_dir, p) / TRIAL_ROW).exists()]
    space = {
        "params": tune.grid_search(todo),
        "sweep_dir": str(sweep_dir),
        "test_episodes": cfg.test_episodes,
        "device": str(run.device),
        "sweep": {"preset": cfg.preset, "env_id": cfg.env_id},
    }

    t_start = time.perf_counter()
    with ray_session(cfg.cpus, cfg.address):  # Ray started here (or joined) and always shut down
        trainable = tune.with_resources(run_trial, {"cpu": 1})
        tune_dir = sweep_dir / "tune"
        name = f"sweep{len(list(tune_dir.glob('sweep*'))) if tune_dir.exists() else 0}"
        t_fit = time.perf_counter()
        if todo:
            tune.Tuner(
                trainable,
                param_space=space,
                run_config=tune.RunConfig(name=name, storage_path=str(tune_dir), verbose=0),
            ).fit()
        t_end = time.perf_counter()

    rows = [
        json.loads((trial_dir_of(sweep_dir, p) / TRIAL_ROW).read_text())
        for p in trials
        if (trial_dir_of(sweep_dir, p) / TRIAL_ROW).exists()
    ]
    rows.sort(key=lambda r: tuple(r[k] for k in (*HYPERS, "seed")))
    timing = {
        "ray_init_seconds": t_fit - t_start,
        "fit_seconds": t_end - t_fit,
        "trial_seconds": sum(r.get("trial_seconds", 0.0) for r in rows),
    }
    summary = report(cfg, grid, rows, sweep_dir, timing)
    return summary


def report(cfg: Config, grid: dict, rows: list[dict], sweep_dir: Path, timing: dict) -> dict:
    fields = list(rows[0]) if rows else []
    with open(sweep_dir / "results.csv.tmp", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(sweep_dir / "results.csv.tmp", sweep_dir / "results.csv")

    configs = {}
    for r in rows:
        configs.setdefault(tuple(r[k] for k in HYPERS), []).append(r)
    table = []
    for key, rs in configs.items():
        tests = torch.tensor([r["test_mean"] for r in rs])
        s = summarize(tests, seed=cfg.seed)
        entry = dict(
            zip(HYPERS, key, strict=False),
            seeds=len(rs),
            test_iqm=iqm(tests),
            test_mean=s["mean"],
            test_ci_low=s["ci_low"],
            test_ci_high=s["ci_high"],
            trial_dirs=[r["trial_dir"] for r in rs],
        )
        for m in METRICS:
            if m != "test_mean":
                entry[m] = sum(r[m] for r in rs) / len(rs)
        table.append(entry)
    # the selection rule: IQM over seeds, then the interval's lower end, then wall time
    table.sort(key=lambda e: (-e["test_iqm"], -e["test_ci_low"], e["wall_time"]))
    # the coursework report's rule (its Fig 5 sort): the longest budget, the widest layer, the most envs, the
    # highest rate, then the lowest mean overall loss and the highest max reward; no test return in it
    report_order = sorted(
        table,
        key=lambda e: (
            -e["episodes"],
            -e["hidden"],
            -e["num_envs"],
            -e["lr"],
            e["mean_overall_loss"],
            -e["max_reward"],
        ),
    )
    lines = markdown_table(table)
    rule = (
        "Sorted by the selection rule: test-return IQM over seeds (higher first), then the lower end of its "
        "95% bootstrap interval over seeds, then mean wall time (shorter first)."
    )
    report_rule = (
        "The coursework report's selection (its Fig 5 sort), beside it: the longest budget, then the widest "
        "hidden layer, the most envs, the highest learning rate, the lowest mean overall loss, the highest "
        "max reward. It never looks at a test return."
    )
    write_text(
        sweep_dir / "results.md",
        f"# A2C sweep ({cfg.preset} preset, {cfg.env_id})\n\n{rule}\n\n"
        + "\n".join(lines)
        + f"\n\n{report_rule}\n\n"
        + "\n".join(markdown_table(report_order[:5]))
        + "\n",
    )
    best = table[0] if table else None
    report_best = report_order[0] if report_order else None
    if best:
        write_json(
            sweep_dir / "best_config.json", {**best_entry(cfg, best), "report_rule": best_entry(cfg, report_best)}
        )
        plot_metrics(rows, grid, sweep_dir)
        plot_best_curves(rows, best, sweep_dir)
    summary = {
        "trials": len(rows),
        "configurations": len(table),
        "preset": cfg.preset,
        "env_id": cfg.env_id,
        "best": best,
        "best_by_report_rule": report_best,
        "table": table,
        "train_seconds_total": sum(r["wall_time"] for r in rows),
        **timing,
        "trials_per_hour": 3600 * len(rows) / max(timing["fit_seconds"], 1e-9),
    }
    write_json(sweep_dir / "summary.json", summary)
    print("\n".join(lines[:12]))
    print(
        f"{len(rows)} trials, {len(table)} configurations; Ray start {timing['ray_init_seconds']:.1f} s, "
        f"sweep {timing['fit_seconds']:.1f} s ({summary['trials_per_hour']:.0f} trials/hour), of which training "
        f"{summary['train_seconds_total']:.1f} s and whole trials (training, evaluation, test) "
        f"{timing['trial_seconds']:.1f} s summed over trials; results in {sweep_dir}"
    )
    return summary


def markdown_table(table: list[dict]) -> list[str]:
    lines = [
        "| rank | "
        + " | ".join(HYPERS)
        + " | seeds | test IQM | test mean [95% CI] | "
        + " | ".join(m for m in METRICS if m != "test_mean")
        + " |",
        "|" + "---|" * (len(HYPERS) + 4 + len(METRICS) - 1),
    ]
    for i, e in enumerate(table, 1):
        lines.append(
            f"| {i} | " + " | ".join(str(e[k]) for k in HYPERS) + f" | {e['seeds']} | {e['test_iqm']:.1f} | "
            f"{e['test_mean']:.1f} [{e['test_ci_low']:.1f}, {e['test_ci_high']:.1f}] | "
            + " | ".join(f"{e[m]:.4g}" for m in METRICS if m != "test_mean")
            + " |"
        )
    return lines


def best_entry(cfg: Config, entry: dict) -> dict:
    """A selected configuration: its A2C config, the command that trains it alone, its trials' directories."""
    best_cfg = trial_config(cfg, {**entry, "seed": cfg.seed}, Path("runs/a2c_cartpole/best"), cfg.test_episodes, "auto")
    fields = {k: v for k, v in dataclasses.asdict(best_cfg).items() if k not in ("out", "resume")}
    budget = "--vector-steps" if cfg.preset == "coursework" else "--episodes"
    args = [
        f"--preset={cfg.preset}",
        f"--env-id={cfg.env_id}",
        f"--num-envs={entry['num_envs']}",
        f"--lr={entry['lr']}",
        f"--hidden={entry['hidden']}",
        f"{budget}={entry['episodes']}",
        "--early-stop=0",
    ]
    return {
        "config": fields,
        "hypers": {k: entry[k] for k in HYPERS},
        "trial_dirs": entry["trial_dirs"],
        "args": args,
        "command": "python recipes/a2c_cartpole.py " + " ".join(args),
    }


def plot_metrics(rows: list[dict], grid: dict, sweep_dir: Path) -> None:
    for h in (h for h in HYPERS if len(grid[h]) >= 2):
        save_figure(scatter_panels(rows, h, METRICS), sweep_dir / f"metrics_vs_{h}.png")


def plot_best_curves(rows: list[dict], best: dict, sweep_dir: Path) -> None:
    trials = [r for r in rows if all(r[k] == best[k] for k in HYPERS)]
    evals = [a2c.read_summary(Path(r["trial_dir"]))["evaluations"] for r in trials]
    curves = [([e["frames"] for e in ev], [e["mean"] for e in ev]) for ev in evals]
    fig = band_plot(
        curves, xlabel="frames", ylabel="greedy evaluation return", title=" ".join(f"{k}={best[k]}" for k in HYPERS)
    )
    save_figure(fig, sweep_dir / "best_learning_curves.png")


if __name__ == "__main__":
    run_cli(Config, main)
