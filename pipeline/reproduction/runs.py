"""The child runs of ``recipes/reproduce.py coursework``, each a recipe run as a guarded command
(:mod:`pipeline.reproduction.children`), each read back instead of rerun when a resumed directory holds it.

Layout of a reproduction directory: ``maze/<preset>_seed<k>/``, ``sweep_v1/``, ``sweep_v0/``,
``optimizers/<optimizer>_seed<k>/``, ``cross/`` (the sweeps' selected models), and for a full run
``configs/<env>_<hypers>_seed<k>/`` (Fig 5's rows and each sweep's selected configuration on every seed) and
``cross_seeds/`` (the cross-test of the selected configurations' seeds).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from pipeline.algos import a2c, tabular_td
from pipeline.reproduction.children import finished, run_child, run_recipe_child, run_recipe_children
from pipeline.run.launch import shown_command

LIFTED_CAP = 1000  # Fig 2.2's maze runs: episodes capped at 1,000 x size^2 steps, in effect none
QUICK_GRID = {"num_envs": [12, 24], "lr": [0.001, 0.003], "hidden": [64, 128], "episodes": [2500, 5000]}
QUICK_OPTIM_STEPS = 5000
SMOKE_MAZE: dict = {"sizes": (7, 9), "episodes": 30, "num_envs": 5, "compile": "off", "fused_steps": 64}
SMOKE: dict = {
    "grid": {"num_envs": [4], "lr": [0.001, 0.003], "hidden": [16], "episodes": [100]},
    "optim_steps": 100,
    "test_episodes": 5,
}
HYPERS = ("num_envs", "lr", "hidden", "episodes")


def maze_runs(cfg, out: Path, seeds: list[int], commands: list[str], resume: bool) -> dict[str, list[list[dict]]]:
    """Tasks 1-2: the maze's two report settings (Fig 2.1: --preset coursework; Fig 2.2: --preset fig2.2)."""
    runs: dict[str, list[list[dict]]] = {}
    for preset in ("coursework", "fig2.2"):
        # Fig 2.2's episodes run to 41,764 steps on average: past the project's cap of 10 x size^2, so its runs
        # lift the cap (the report had none) and its averages are not cut (docs/reproduction/maze.md)
        lifted = {"max_steps_factor": LIFTED_CAP} if preset == "fig2.2" else {}
        runs[preset] = [
            run_recipe_child(
                "qmaze_tabular",
                tabular_td.config_for(
                    preset,
                    seed=seed,
                    out=out / "maze" / f"{preset}_seed{seed}",
                    overwrite=True,
                    progress=False,
                    device=cfg.device,
                    **(SMOKE_MAZE if cfg.smoke else lifted),
                ),
                resume,
            )["runs"]
            for seed in seeds
        ]
        flags = ["--max-steps-factor", str(LIFTED_CAP)] if lifted else []
        commands.append(shown_command("qmaze_tabular", ["--preset", preset, "--seed", str(seeds[0]), *flags]))
    return runs


def sweep(cfg, out: Path, env_id: str, commands: list[str], resume: bool) -> dict:
    """Task 3 (CartPole-v1) or Task 4's model (CartPole-v0): the report's grid with its A2C, on Ray; a resumed
    sweep that had not finished goes on through ``a2c_sweep.py --resume``."""
    argv = ["--preset", "coursework", "--env-id", env_id, "--seeds", str(cfg.sweep_seeds), "--seed", str(cfg.seed)]
    argv += ["--device", cfg.device]
    if cfg.quick or cfg.smoke:
        argv += ["--grid", json.dumps(SMOKE["grid"] if cfg.smoke else QUICK_GRID)]
    if cfg.smoke:
        argv += ["--test-episodes", str(SMOKE["test_episodes"])]
    argv += ["--address", cfg.address] if cfg.address else []
    argv += ["--cpus", str(cfg.cpus)] if cfg.cpus else []
    commands.append(shown_command("a2c_sweep", argv))
    if resume and (done := finished(out)) is not None:
        return done
    if resume and (out / "config.json").is_file():
        return run_child("a2c_sweep", ["--resume", str(out)], out)
    return run_child("a2c_sweep", [*argv, "--out", str(out), "--overwrite"], out)


def _a2c(cfg, env_id: str, out: Path, seed: int, **fields) -> a2c.Config:
    smoke = {"vector_steps": SMOKE["optim_steps"], "test_episodes": SMOKE["test_episodes"]} if cfg.smoke else {}
    return a2c.config_for(
        env_id,
        "coursework",
        seed=seed,
        progress=False,
        out=out,
        overwrite=True,
        device=cfg.device,
        **{**fields, **smoke},
    )


def workers(cfg) -> int:
    """Child runs at a time: ``--cpus``, else every core (each A2C run trains on one thread)."""
    return cfg.cpus or os.cpu_count() or 1


def optimizer_pair(cfg, out: Path, seeds: list[int], commands: list[str], resume: bool) -> tuple[list, list]:
    """Task 3's "RMSProp clearly stabilised the reward variance": the report's A2C with Adam and with RMSprop."""
    quick = {"vector_steps": QUICK_OPTIM_STEPS} if cfg.quick else {}
    pairs = [(optimizer, seed) for optimizer in ("adam", "rmsprop") for seed in seeds]
    cfgs = [
        _a2c(cfg, "CartPole-v1", out / f"{optimizer}_seed{seed}", seed, optimizer=optimizer, **quick)
        for optimizer, seed in pairs
    ]
    done = run_recipe_children("a2c_cartpole", cfgs, resume, workers(cfg))
    steps = SMOKE["optim_steps"] if cfg.smoke else QUICK_OPTIM_STEPS if cfg.quick else None
    flags = ["--vector-steps", str(steps)] if steps else []
    for optimizer in ("adam", "rmsprop"):
        commands.append(shown_command("a2c_cartpole", ["--preset", "coursework", "--optimizer", optimizer, *flags]))
    return done[: len(seeds)], done[len(seeds) :]


def config_runs(cfg, out: Path, configs: list[tuple[str, dict]], seeds: list[int], resume: bool) -> list[list[Path]]:
    """Grid configurations (each ``(env_id, hypers)``: num_envs, lr, hidden, episodes as vector steps) trained on
    every seed, as the sweep's trials are (no early stop), ``workers(cfg)`` runs at a time; returns each
    configuration's run directories."""
    dirs, cfgs = [], []
    for env_id, hypers in configs:
        name = f"{env_id}_e{hypers['num_envs']}_lr{hypers['lr']}_h{hypers['hidden']}_s{hypers['episodes']}"
        dirs.append([out / f"{name}_seed{seed}" for seed in seeds])
        fields = dict(num_envs=hypers["num_envs"], lr=hypers["lr"], hidden=(hypers["hidden"],), early_stop=0)
        cfgs += [
            _a2c(cfg, env_id, run_dir, seed, **fields, vector_steps=hypers["episodes"])
            for run_dir, seed in zip(dirs[-1], seeds, strict=True)
        ]
    run_recipe_children("a2c_cartpole", cfgs, resume, workers(cfg))
    return dirs


def cross_test(cfg, out: Path, argv: list[str], resume: bool) -> dict:
    plays = ["--plays", str(SMOKE["test_episodes"])] if cfg.smoke else []
    return run_child("cross_eval", [*argv, *plays, "--out", str(out), "--overwrite"], out, resume=resume)


def summaries(dirs: list) -> list[dict]:
    return [json.loads((Path(d) / "summary.json").read_text()) for d in dirs]


def table_runs(table: list[dict], hypers: dict) -> list[dict]:
    """The sweep's own trials of a configuration (the budget aside: its largest in the grid), for a run whose
    budgets are reduced and trains no configuration apart."""
    same = [e for e in table if all(e[h] == hypers[h] for h in ("num_envs", "lr", "hidden"))]
    return summaries(max(same, key=lambda e: e["episodes"])["trial_dirs"]) if same else []


def budget_of(cfg) -> str:
    """A reproduction's budget: ``smoke``, ``quick`` or ``full`` (the document's own)."""
    return "smoke" if cfg.smoke else "quick" if cfg.quick else "full"


def command_of(cfg) -> str:
    """The command that makes a reproduction again (its directory aside)."""
    argv = [cfg.document, *([f"--{budget_of(cfg)}"] if budget_of(cfg) != "full" else []), "--seed", str(cfg.seed)]
    if cfg.document == "coursework":
        argv += ["--seeds", str(cfg.seeds), *(["--sweep-seeds", str(cfg.sweep_seeds)] if cfg.sweep_seeds != 1 else [])]
    return shown_command("reproduce", argv)
