"""What an A2C hyperparameter sweep is made of and what it reports: one trial's config and row, the results table,
the two selection rules, ``best_config.json`` and the figures.

The sweep itself (the grid, the trials on Ray Tune, resume) is ``recipes/a2c_sweep.py``; every trial runs
``recipes/a2c_cartpole.py`` as a command with :func:`trial_config`.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import os
from pathlib import Path
from typing import Protocol

import torch

from pipeline.algos.a2c.config import Config, config_for, validate
from pipeline.algos.a2c.report import read_summary
from pipeline.analysis.plots import band_plot, scatter_panels
from pipeline.analysis.stats import iqm, summarize
from pipeline.run.errors import ConfigError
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


class SweepSettings(Protocol):
    """The fields of the sweep's config that its trials and its report read."""

    @property
    def preset(self) -> str: ...
    @property
    def env_id(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def test_episodes(self) -> int: ...


def trial_config(params: dict, *, preset: str, env_id: str, trial_dir: Path, test_episodes: int, device: str) -> Config:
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
    if preset == "coursework":
        return config_for(env_id, "coursework", **common, vector_steps=params["episodes"])
    return config_for(
        env_id,
        **common,
        episodes=params["episodes"],
        frames=10**9,
        eval_every=max(1000, params["num_envs"] * 5 * 50),
    )


def check_trials(grid: dict, settings: dict, seed: int, blame: str = "") -> None:
    """Refuse the first trial of ``grid`` whose A2C config is bad, in one line naming the field as its flag
    (``blame``: ``"--grid "`` when the grid was given on the command line)."""
    for combo in itertools.product(*grid.values()):
        params = dict(zip(grid, combo, strict=False), seed=seed)
        try:
            validate(trial_config(params, **settings, trial_dir=Path(".")))
        except ConfigError as err:
            raise ConfigError(f"{blame}trial {params}: {err.as_flags()}") from None
        except (TypeError, ValueError) as err:
            raise ConfigError(f"{blame}trial {params}: {err}") from None


def trial_dir_of(sweep_dir: Path | str, params: dict) -> Path:
    return Path(sweep_dir) / "trials" / "_".join(f"{k}{params[k]}" for k in (*HYPERS, "seed"))


def trial_row(params: dict, trial_dir: Path, s: dict, seconds: float) -> dict:
    """A finished trial's row of ``results.csv``: its grid point, its test and the metrics of its summary ``s``."""
    return {
        **{k: params[k] for k in (*HYPERS, "seed")},
        "trial_dir": str(trial_dir),
        "frames": s["frames"],
        "test_mean": s["test"]["mean"],
        "test_std": s["test"]["std"],
        "test_min": s["test"]["min"],
        "test_max": s["test"]["max"],
        "solved_plays": s["test"]["solved_plays"],
        **{k: s[k] for k in METRICS if k in s},
        "trial_seconds": seconds,
    }


def report(cfg: SweepSettings, grid: dict, rows: list[dict], sweep_dir: Path, timing: dict) -> dict:
    """Write ``results.csv``, ``results.md``, ``best_config.json``, the figures and ``summary.json``; print the
    table's head and the timings; return the summary."""
    fields = list(rows[0]) if rows else []
    with open(sweep_dir / "results.csv.tmp", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(sweep_dir / "results.csv.tmp", sweep_dir / "results.csv")

    table = configurations(rows, cfg.seed)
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
    if best and report_best:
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


def configurations(rows: list[dict], seed: int) -> list[dict]:
    """One entry per grid point over its seeds: the test's IQM, mean and 95% interval, the other metrics' means."""
    configs: dict[tuple, list[dict]] = {}
    for r in rows:
        configs.setdefault(tuple(r[k] for k in HYPERS), []).append(r)
    table = []
    for key, rs in configs.items():
        tests = torch.tensor([r["test_mean"] for r in rs])
        s = summarize(tests, seed=seed)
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
    return table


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


def best_entry(cfg: SweepSettings, entry: dict) -> dict:
    """A selected configuration: its A2C config, the command that trains it alone, its trials' directories."""
    best_cfg = trial_config(
        {**entry, "seed": cfg.seed},
        preset=cfg.preset,
        env_id=cfg.env_id,
        trial_dir=Path("runs/a2c_cartpole/best"),
        test_episodes=cfg.test_episodes,
        device="auto",
    )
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
    evals = [read_summary(Path(r["trial_dir"]))["evaluations"] for r in trials]
    curves = [([e["frames"] for e in ev], [e["mean"] for e in ev]) for ev in evals]
    fig = band_plot(
        curves, xlabel="frames", ylabel="greedy evaluation return", title=" ".join(f"{k}={best[k]}" for k in HYPERS)
    )
    save_figure(fig, sweep_dir / "best_learning_curves.png")
