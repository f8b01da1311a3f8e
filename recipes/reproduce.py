"""Reproduce a document: every task at its settings, then each of its numbers and claims judged by measurement.

    python recipes/reproduce.py coursework --out runs/repro_full        # the report's settings, 5 seeds (hours)
    python recipes/reproduce.py coursework --quick --out runs/repro     # reduced budgets: provisional verdicts
    python recipes/reproduce.py coursework --resume runs/repro_full     # finish it, or judge it again
    python recipes/reproduce.py coursework --address auto               # the sweeps on a Ray cluster
    python recipes/reproduce.py lecture --out runs/lecture              # exp01-exp09's numbers

Writes ``DIR/claims.json`` (the run's command, budget, machine and one entry per claim: id, where, claim,
document, measured, interval, rule, n, budget, verdict, why; ``pipeline.analysis.claims.verdict`` recomputes any
verdict from its entry) and ``DIR/report.md``, its rendering (``pipeline.reproduction.page.render``). Every task
runs its recipe as a command, so each part is also one command a reader can rerun alone (listed in the page);
the children end when this process ends, however it is stopped.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import tyro

from pipeline.analysis import claims as judged
from pipeline.reproduction import coursework, lecture, runs
from pipeline.reproduction.children import run_child
from pipeline.reproduction.facts import fact_measurements
from pipeline.reproduction.page import WallClock, machine, render
from pipeline.reproduction.runs import budget_of, command_of
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.launch import shown_command
from pipeline.run.rundir import read_config, release_lock, write_json, write_text


@dataclass(frozen=True)
class Config(RunConfig):
    """Reproduce a document's experiments and judge its claims."""

    document: tyro.conf.Positional[Literal["coursework", "lecture"]] = "coursework"
    """Which document: coursework (the coursework report) or lecture (the lecture's exp01-exp09)."""
    quick: bool = False
    """Reduced budgets (stated in report.md): provisional verdicts, none counted."""
    smoke: bool = False
    """The smallest run through every step, in minutes (for tests): its verdicts judge nothing."""
    seeds: int | None = None
    """coursework: seeds of the maze runs, the optimiser pair and (full runs) Fig 5's and the selected
    configurations (default 5, the rules' minimum; --quick 2, --smoke 1). The lecture takes none."""
    sweep_seeds: int = 1
    """coursework: seeds per configuration of the two sweeps (the report ran 1: its 54 models)."""
    address: str | None = None
    """coursework: a Ray cluster for the sweeps (default: Ray on this machine)."""
    cpus: int | None = None
    """coursework: CPUs to use: the local Ray's for the sweeps, and the A2C runs trained at a time (default: all)."""
    resume: Path | None = None
    """A reproduction directory to finish and judge again with its stored settings: finished child runs are
    read, not rerun (the other flags are those it stored)."""


def validate(cfg: Config) -> Config:
    """``cfg`` checked (one line and exit 2 on bad input, before any work), a resume read from its directory."""
    if cfg.resume is not None:
        stored = Path(cfg.resume) / "config.json"
        try:
            document = json.loads(stored.read_text())["config"]["document"]
        except (OSError, ValueError, KeyError, TypeError):
            document = None
        if document not in ("coursework", "lecture"):
            raise ConfigError(f"resume {str(cfg.resume)!r} is not a reproduction directory", "resume")
        cfg = read_config(cfg.resume, Config, "reproduce", overwrite=True)
    if cfg.quick and cfg.smoke:
        raise ConfigError("give quick or smoke, not both", "quick", "smoke")
    if cfg.cpus is not None and cfg.cpus < 1:
        raise ConfigError(f"cpus must be >= 1, got {cfg.cpus}", "cpus")
    if cfg.document == "lecture":
        unused = [f for f in ("seeds", "address", "cpus") if getattr(cfg, f) is not None]
        unused += ["sweep_seeds"] if cfg.sweep_seeds != 1 else []
        if unused:
            raise ConfigError(f"the lecture does not use {', '.join(unused)}", *unused)
        return cfg
    if cfg.sweep_seeds < 1:
        raise ConfigError(f"sweep_seeds must be >= 1, got {cfg.sweep_seeds}", "sweep_seeds")
    seeds = cfg.seeds if cfg.seeds is not None else 1 if cfg.smoke else 2 if cfg.quick else judged.MIN_RUNS
    if seeds < 1 or (budget_of(cfg) == "full" and seeds < judged.MIN_RUNS):
        least = judged.MIN_RUNS if budget_of(cfg) == "full" else 1
        raise ConfigError(f"seeds must be >= {least} for a {budget_of(cfg)} run, got {seeds}", "seeds")
    return replace(cfg, seeds=seeds)


def run_coursework(cfg: Config, out: Path, commands: list[str]) -> tuple[list[dict], str]:
    """Tasks 1-4 at the report's settings, then every row of the claims judged. Returns the entries and the
    page's notes."""
    resume, seeds = cfg.resume is not None, list(range(cfg.seed, cfg.seed + (cfg.seeds or 1)))
    # Tasks 1-2: the maze at the report's two settings
    maze = runs.maze_runs(cfg, out, seeds, commands, resume)
    # Task 3: the sweep on CartPole-v1, and the optimiser pair
    v1 = runs.sweep(cfg, out / "sweep_v1", "CartPole-v1", commands, resume)
    adam, rmsprop = runs.optimizer_pair(cfg, out / "optimizers", seeds, commands, resume)
    # Task 4: the sweep on CartPole-v0, each sweep's model by the report's rule, tested both ways
    v0 = runs.sweep(cfg, out / "sweep_v0", "CartPole-v0", commands, resume)
    sweeps = ["--v0-sweep", str(out / "sweep_v0"), "--v1-sweep", str(out / "sweep_v1"), "--rule", "report"]
    cross = runs.cross_test(cfg, out / "cross", sweeps, resume)
    commands.append(shown_command("cross_eval", ["--v0-sweep", "V0", "--v1-sweep", "V1", "--rule", "report"]))
    selected = {s["env_id"]: {h: s["best_by_report_rule"][h] for h in runs.HYPERS} for s in (v0, v1)}

    # Full runs: Fig 5's rows and the selected configurations on every seed, and their cross-test
    if budget_of(cfg) == "full":
        rows = [("CartPole-v1", row) for row in coursework.FIG5] + list(selected.items())
        groups = runs.config_runs(cfg, out / "configs", rows, seeds, resume)  # all of them, cores at a time
        fig5 = {k: runs.summaries(d) for k, d in enumerate(groups[: len(coursework.FIG5)], 1)}
        dirs = dict(zip(selected, groups[len(coursework.FIG5) :], strict=True))
        argv = ["--v0-runs", *map(str, dirs["CartPole-v0"]), "--v1-runs", *map(str, dirs["CartPole-v1"])]
        seeded = runs.cross_test(cfg, out / "cross_seeds", argv, resume)
        task4 = {env: runs.summaries(d) for env, d in dirs.items()}
        commands.append(shown_command("cross_eval", ["--v0-runs", "V0_RUNS...", "--v1-runs", "V1_RUNS..."]))
    else:
        fig5 = {k: runs.table_runs(v1["table"], row) for k, row in enumerate(coursework.FIG5, 1)}
        task4 = {s["env_id"]: runs.summaries(s["best_by_report_rule"]["trial_dirs"]) for s in (v0, v1)}
        seeded = cross

    # Judge: every row of the claims on what the runs measured
    measured = {
        **fact_measurements("coursework"),
        **coursework.maze_measurements(maze),
        **coursework.a2c_measurements(fig5, task4, adam, rmsprop, v1["table"], seeded, selected),
    }
    entries = coursework.coursework_claims(measured, budget_of(cfg))
    tested = "cross_seeds" if seeded is not cross else "cross"
    # the figures named as docs/reproduction/ keeps them, so a committed page's links hold
    for name, src in (("coursework_sweep_metrics_vs_lr.png", "sweep_v1/metrics_vs_lr.png"),
                      ("coursework_cross_test_rewards.png", f"{tested}/test_rewards.png")):  # fmt: skip
        if (out / src).exists():
            shutil.copyfile(out / src, out / name)
    return entries, coursework.notes(seeded["matrix"], selected)


def run_lecture(cfg: Config, out: Path, commands: list[str]) -> tuple[list[dict], str]:
    """exp01-exp09: the setup check, the random policy's episodes, the returns, the policy comparison (twice from
    the same seed: the determinism check). Returns the entries and the page's notes."""
    episodes = {"smoke": "20", "quick": "200", "full": "1000"}[budget_of(cfg)]
    jobs = [
        ("check_setup", []),
        ("rl_basics", ["--episodes", episodes]),
        ("returns_discounting", []),
        ("policy_comparison", ["--episodes", episodes, "--tags", "lecture"]),
        ("policy_comparison", ["--episodes", episodes]),
    ]
    done = []
    for k, (name, argv) in enumerate(jobs):
        argv = [*argv, "--seed", str(cfg.seed), "--device", cfg.device]
        commands.append(shown_command(name, argv))
        run_dir = out / f"{k}_{name}"
        done.append(run_child(name, [*argv, "--out", str(run_dir), "--overwrite"], run_dir, resume=bool(cfg.resume)))
    check, basics, disc, comp, again = done
    entries = [
        *lecture.setup_claims(check),
        *lecture.returns_claims(disc),
        *lecture.random_policy_claims(basics),
        *lecture.comparison_claims(comp, again, cfg.seed),
        *lecture.fact_claims(fact_measurements("lecture")),
    ]
    for name in ("return_distributions.png", "return_vs_epsilon.png"):  # named as docs/reproduction/ keeps them
        if (out / "3_policy_comparison" / name).exists():
            shutil.copyfile(out / "3_policy_comparison" / name, out / f"lecture_{name}")
    return judged.tagged(entries, budget_of(cfg)), lecture.notes(comp["policies"], episodes)


def main(cfg: Config) -> dict:
    cfg = validate(cfg)
    run = start_run(cfg, "reproduce")
    out, commands = run.dir, []
    clock = WallClock(out / "wall.json", resumed=cfg.resume is not None)
    entries, notes = (run_lecture if cfg.document == "lecture" else run_coursework)(cfg, out, commands)
    minutes = clock.minutes()
    payload = {
        "document": cfg.document,
        "budget": budget_of(cfg),
        "command": command_of(cfg),
        "seed": cfg.seed,
        "minutes": minutes,
        "machine": machine(),
        "commands": commands,
        "notes": notes,
        "entries": entries,
    }
    write_json(out / "claims.json", payload)
    write_text(out / "report.md", render(payload))
    summary = {"document": cfg.document, "budget": budget_of(cfg), "minutes": minutes, "claims": len(entries)}
    summary.update(judged.counts(entries))
    write_json(out / "summary.json", summary)
    release_lock(out)
    print(f"{judged.headline(entries)} {minutes:.1f} minutes; {out / 'report.md'}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
