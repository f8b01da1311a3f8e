"""Reproduce a document: every task at its settings, then each of its numbers and claims judged by measurement.

    python recipes/reproduce.py coursework --quick --out runs/repro     # ~15 minutes on 2 cores, reduced budgets
    python recipes/reproduce.py coursework --out runs/repro_full        # the report's settings (hours on 2 cores)
    python recipes/reproduce.py coursework --address auto               # the sweeps on a Ray cluster
    python recipes/reproduce.py lecture --quick --out runs/lecture      # exp01-exp09's numbers, ~2 minutes

Writes ``DIR/claims.json`` (one entry per claim: id, where, claim, document, measured, interval, rule, verdict, why;
``pipeline.analysis.claims.verdict`` recomputes any verdict from its entry) and ``DIR/report.md`` (the tables
beside the report's, the figures, the claims). Every task runs its recipe as a command (``run_recipe``), so each
part is also one command a reader can rerun alone: they are listed in ``report.md``.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

from pipeline.algos import a2c, tabular
from pipeline.analysis import claims as judged
from pipeline.reproduction import coursework, lecture
from pipeline.run.cli import run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.launch import run_command, run_recipe, shown_command
from pipeline.run.rundir import release_lock, write_json, write_text

# What --quick changes, stated in report.md: the maze at the report's settings but fewer seeds; the sweeps on a
# 2 x 2 x 2 x 2 corner of the grid at a twentieth of its budgets; the Adam/RMSprop pair at 5,000 vector steps
QUICK_GRID = {"num_envs": [12, 24], "lr": [0.001, 0.003], "hidden": [64, 128], "episodes": [2500, 5000]}
QUICK_OPTIM_STEPS = 5000
LIFTED_CAP = 1000  # Fig 2.2's maze runs: episodes capped at 1,000 x size^2 steps, in effect none
# --smoke: the smallest run through every step (the tests); its numbers judge nothing about the report
SMOKE = {
    "maze": {"sizes": (7, 9), "episodes": 30, "num_envs": 5, "compile": False, "fused_steps": 64},
    "grid": {"num_envs": [4], "lr": [0.001, 0.003], "hidden": [16], "episodes": [100]},
    "optim_steps": 100,
    "test_episodes": 5,
}


@dataclass(frozen=True)
class Config(RunConfig):
    """Reproduce a document's experiments and judge its claims."""

    document: tyro.conf.Positional[Literal["coursework", "lecture"]] = "coursework"
    """Which document: coursework (the coursework report) or lecture (the lecture's exp01-exp09)."""
    quick: bool = False
    """Reduced budgets (stated in report.md): ~15 minutes on 2 cores."""
    smoke: bool = False
    """The smallest run through every step, in ~2 minutes (for tests): its numbers judge nothing."""
    seeds: int | None = None
    """Seeds of the maze runs and of the Adam/RMSprop pair (default: 3; --quick 2); the sweeps run --sweep-seeds."""
    sweep_seeds: int = 1
    """Seeds per configuration of the two sweeps (the report ran 1: its 54 models)."""
    address: str | None = None
    """A Ray cluster for the sweeps (default: Ray on this machine)."""
    cpus: int | None = None
    """CPUs the local Ray may use for the sweeps (default: all)."""


def maze_runs(cfg: Config, out: Path, seeds: list[int], commands: list[str]) -> dict[str, list[list[dict]]]:
    """Tasks 1-2: the maze's two report settings (Fig 2.1: --preset coursework; Fig 2.2: --preset fig2.2)."""
    runs = {}
    for preset in ("coursework", "fig2.2"):
        runs[preset] = []
        for seed in seeds:
            # Fig 2.2's episodes run to 41,764 steps on average: past the project's cap of 10 x size^2, so its
            # runs lift the cap (the report had none) and its averages are not cut (docs/reproduction/maze.md)
            lifted = {"max_steps_factor": LIFTED_CAP} if preset == "fig2.2" else {}
            maze = tabular.Config(
                preset=preset,
                seed=seed,
                out=out / "maze" / f"{preset}_seed{seed}",
                overwrite=True,
                progress=False,
                device=cfg.device,
                **(SMOKE["maze"] if cfg.smoke else lifted),
            )
            runs[preset].append(run_recipe("qmaze_tabular", maze)["runs"])
        commands.append(
            shown_command(
                "qmaze_tabular",
                [
                    "--preset",
                    preset,
                    "--seed",
                    str(seeds[0]),
                    *(["--max-steps-factor", str(LIFTED_CAP)] if lifted else []),
                ],
            )
        )
    return runs


def sweep(cfg: Config, out: Path, env_id: str, commands: list[str]) -> dict:
    """Task 3 (CartPole-v1) or Task 4's model (CartPole-v0): the report's grid with its A2C, on Ray."""
    argv = [
        "--preset",
        "coursework",
        "--env-id",
        env_id,
        "--seeds",
        str(cfg.sweep_seeds),
        "--seed",
        str(cfg.seed),
        "--device",
        cfg.device,
    ]
    if cfg.quick or cfg.smoke:
        argv += ["--grid", json.dumps(SMOKE["grid"] if cfg.smoke else QUICK_GRID)]
    if cfg.smoke:
        argv += ["--test-episodes", str(SMOKE["test_episodes"])]
    if cfg.address:
        argv += ["--address", cfg.address]
    if cfg.cpus:
        argv += ["--cpus", str(cfg.cpus)]
    commands.append(shown_command("a2c_sweep", argv))
    return run_command("a2c_sweep", [*argv, "--out", str(out), "--overwrite"], out)


def optimizer_pair(cfg: Config, out: Path, seeds: list[int], commands: list[str]) -> tuple[list[dict], list[dict]]:
    """Task 3's "RMSProp clearly stabilised the reward variance": the report's A2C with Adam and with RMSprop."""
    runs = {}
    for optimizer in ("adam", "rmsprop"):
        runs[optimizer] = []
        for seed in seeds:
            run = a2c.config_for(
                "CartPole-v1",
                "coursework",
                optimizer=optimizer,
                seed=seed,
                progress=False,
                out=out / f"{optimizer}_seed{seed}",
                overwrite=True,
                device=cfg.device,
                **(
                    {"vector_steps": SMOKE["optim_steps"], "test_episodes": SMOKE["test_episodes"]}
                    if cfg.smoke
                    else {"vector_steps": QUICK_OPTIM_STEPS}
                    if cfg.quick
                    else {}
                ),
            )
            runs[optimizer].append(run_recipe("a2c_cartpole", run))
        steps = SMOKE["optim_steps"] if cfg.smoke else QUICK_OPTIM_STEPS if cfg.quick else None
        commands.append(
            shown_command(
                "a2c_cartpole",
                [
                    "--preset",
                    "coursework",
                    "--optimizer",
                    optimizer,
                    *(["--vector-steps", str(steps)] if steps else []),
                ],
            )
        )
    return runs["adam"], runs["rmsprop"]


def run_lecture(cfg: Config, out: Path) -> tuple[list[dict], list[str], dict]:
    """exp01-exp09: the setup check, the random policy's episodes, the returns, the policy comparison (twice from
    the same seed: the reproducibility criterion). Returns the claims, the commands and the comparison."""
    episodes = "20" if cfg.smoke else "200" if cfg.quick else "1000"
    jobs = [
        ("check_setup", []),
        ("rl_basics", ["--episodes", episodes]),
        ("returns_discounting", []),
        ("policy_comparison", ["--episodes", episodes, "--tags", "lecture"]),
        ("policy_comparison", ["--episodes", episodes]),
    ]
    done, commands = [], []
    for k, (name, argv) in enumerate(jobs):
        argv = [*argv, "--seed", str(cfg.seed), "--device", cfg.device]
        commands.append(shown_command(name, argv))
        done.append(run_command(name, [*argv, "--out", str(out / f"{k}_{name}"), "--overwrite"], out / f"{k}_{name}"))
    check, basics, disc, comp, again = done
    entries = [
        *lecture.setup_claims(check),
        *lecture.returns_claims(disc),
        *lecture.random_policy_claims(basics),
        *lecture.comparison_claims(comp, again, cfg.seed),
    ]
    return entries, commands, comp


def main(cfg: Config) -> dict:
    if cfg.document == "lecture":
        return main_lecture(cfg)
    seeds = list(range(cfg.seed, cfg.seed + (cfg.seeds if cfg.seeds is not None else 2 if cfg.quick else 3)))
    if len(seeds) < 1 or cfg.sweep_seeds < 1:
        raise ConfigError(f"--seeds and --sweep-seeds must be >= 1, got {cfg.seeds}, {cfg.sweep_seeds}")
    if cfg.quick and cfg.smoke:
        raise ConfigError("give --quick or --smoke, not both")
    run = start_run(cfg, "reproduce")
    out, commands, t0 = run.dir, [], time.perf_counter()

    # Tasks 1-2: the maze at the report's two settings
    maze = maze_runs(cfg, out, seeds, commands)
    # Task 3: the sweep on CartPole-v1, and the optimiser pair
    v1 = sweep(cfg, out / "sweep_v1", "CartPole-v1", commands)
    adam, rmsprop = optimizer_pair(cfg, out / "optimizers", seeds, commands)
    # Task 4: the sweep on CartPole-v0, each sweep's model by the report's rule, tested both ways
    sweep(cfg, out / "sweep_v0", "CartPole-v0", commands)
    cross_argv = [
        "--v0-sweep",
        str(out / "sweep_v0"),
        "--v1-sweep",
        str(out / "sweep_v1"),
        "--rule",
        "report",
        *(["--plays", str(SMOKE["test_episodes"])] if cfg.smoke else []),
    ]
    commands.append(shown_command("cross_eval", ["--v0-sweep", "V0", "--v1-sweep", "V1"]))
    cross = run_command("cross_eval", [*cross_argv, "--out", str(out / "cross"), "--overwrite"], out / "cross")

    # Judge: every number and testable claim of Tasks 1-4
    chosen = json.loads((Path(v1["best_by_report_rule"]["trial_dirs"][0]) / "summary.json").read_text())
    entries = [
        *coursework.maze_claims(maze, tabular.REPORT_FIGURES),
        *coursework.sweep_claims(v1["table"], at_report_budget=not (cfg.quick or cfg.smoke)),
        *coursework.optimizer_claims(adam, rmsprop),
        *coursework.cross_claims(cross, coursework.FIG9),
        coursework.variance_growth_claim(chosen["evaluations"]),
    ]
    write_json(out / "claims.json", entries)

    # Report
    minutes = (time.perf_counter() - t0) / 60
    for name, src in (
        ("sweep_v1_metrics_vs_lr.png", out / "sweep_v1" / "metrics_vs_lr.png"),
        ("cross_test_rewards.png", out / "cross" / "test_rewards.png"),
    ):
        if src.exists():
            shutil.copyfile(src, out / name)
    write_text(out / "report.md", report_md(cfg, maze, v1, cross, entries, commands, minutes))
    summary = {
        "document": cfg.document,
        "quick": cfg.quick,
        "minutes": minutes,
        "claims": len(entries),
        **judged.counts(entries),
    }
    write_json(out / "summary.json", summary)
    release_lock(out)
    c = judged.counts(entries)
    print(
        f"{len(entries)} claims: {c['reproduced']} reproduced, {c['not reproduced']} not reproduced, "
        f"{c['not testable']} not testable; {minutes:.1f} minutes; {out / 'report.md'}"
    )
    return summary


def main_lecture(cfg: Config) -> dict:
    if cfg.quick and cfg.smoke:
        raise ConfigError("give --quick or --smoke, not both")
    run = start_run(cfg, "reproduce")
    t0 = time.perf_counter()
    entries, commands, comp = run_lecture(cfg, run.dir)
    write_json(run.dir / "claims.json", entries)
    minutes = (time.perf_counter() - t0) / 60
    for name in ("return_distributions.png", "return_vs_epsilon.png"):
        src = run.dir / "3_policy_comparison" / name
        if src.exists():
            shutil.copyfile(src, run.dir / name)
    kind = "smoke" if cfg.smoke else "quick" if cfg.quick else "full"
    episodes = {"smoke": 20, "quick": 200, "full": 1000}[kind]
    lines = [
        f"# The lecture, reproduced ({kind} run)",
        "",
        f"Made by `python recipes/reproduce.py lecture{'' if kind == 'full' else ' --' + kind}` in {minutes:.1f} "
        f"minutes (seed {cfg.seed}): {episodes} episodes per policy on CartPole-v1, every policy on the same "
        "starts (episode i from seed i). The lecture's \"mean +- x\" is read as the mean and the episodes' "
        "standard deviation, each held against its 95% bootstrap interval; a success rate against its 95% "
        'Wilson interval; a range it states ("15-30") must hold our number.',
        "",
        "## The commands",
        "",
        *[f"- `{c}`" for c in commands],
        "",
        "## The policies",
        "",
        "| policy | mean | std | 95% CI of the mean | success |",
        "|---|---|---|---|---|",
        *[
            f"| {n} | {t['mean']:.1f} | {t['std']:.1f} | [{t['ci_low']:.1f}, {t['ci_high']:.1f}] | "
            f"{t['success_rate']:.0%} |"
            for n, t in comp["policies"].items()
        ],
        "",
        "![returns](return_distributions.png)",
        "",
        "![epsilon](return_vs_epsilon.png)",
        "",
        "## Every claim",
        "",
        judged.markdown(entries),
        "",
    ]
    write_text(run.dir / "report.md", "\n".join(lines))
    summary = {
        "document": "lecture",
        "quick": cfg.quick,
        "minutes": minutes,
        "claims": len(entries),
        **judged.counts(entries),
    }
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    c = judged.counts(entries)
    print(
        f"{len(entries)} claims: {c['reproduced']} reproduced, {c['not reproduced']} not reproduced, "
        f"{c['not testable']} not testable; {minutes:.1f} minutes; {run.dir / 'report.md'}"
    )
    return summary


def report_md(
    cfg: Config, maze: dict, v1: dict, cross: dict, entries: list[dict], commands: list[str], minutes: float
) -> str:
    budget = (
        "**A smoke run (--smoke)**: the smallest budgets through every step; its numbers judge nothing."
        if cfg.smoke
        else f"**Reduced budgets (--quick):** the maze at the report's settings on {len(maze['coursework'])} seeds; "
        f"each sweep on the corner {json.dumps(QUICK_GRID)} of the report's grid (budgets in vector steps, a "
        f"twentieth of its 50,000 / 100,000), {cfg.sweep_seeds} seed per configuration; the Adam/RMSprop pair "
        f"at {QUICK_OPTIM_STEPS:,} vector steps. Fig 5's rows need the full budgets and are marked not testable."
        if cfg.quick
        else f"The report's settings throughout; sweeps with {cfg.sweep_seeds} seed(s) per "
        f"configuration, the maze and the optimiser pair on {len(maze['coursework'])} seeds."
    )
    kind = "smoke" if cfg.smoke else "quick" if cfg.quick else "full"
    lines = [
        f"# The coursework report, reproduced ({kind} run)",
        "",
        f"Made by `python recipes/reproduce.py coursework{'' if kind == 'full' else ' --' + kind}` in {minutes:.0f} "
        f"minutes (seed {cfg.seed}). {budget}",
        "",
        "Every verdict follows from its entry's rule (`within`: the report's number inside the interval; `sign`: "
        "the measured sign is the report's; `at_least` / `at_most`: against the report's or the stated bound), "
        "and `pipeline.analysis.claims.verdict` recomputes it from `claims.json`.",
        "",
        "## The commands",
        "",
        *[f"- `{c}`" for c in commands],
        "",
        "## Task 4: Fig 9 beside ours",
        "",
        "```",
        coursework.fig9_table(cross["matrix"]),
        "```",
        "",
        "Selected by the report's rule on CartPole-v1: "
        + ", ".join(f"{h} {v1['best_by_report_rule'][h]}" for h in ("num_envs", "lr", "hidden", "episodes"))
        + ".",
        "",
        "![cross-test](cross_test_rewards.png)",
        "",
        "![sweep](sweep_v1_metrics_vs_lr.png)",
        "",
        "## Every claim",
        "",
        judged.markdown(entries),
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    run_cli(Config, main)
