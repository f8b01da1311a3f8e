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

import dataclasses
import itertools
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import torch

from pipeline.algos.a2c.sweep import HYPERS, TRIAL_ROW, check_trials, report, trial_config, trial_dir_of, trial_row
from pipeline.run.cli import flag_value, run_cli
from pipeline.run.config import RunConfig, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.launch import run_recipe
from pipeline.run.parallel import StudyConfig, ray_session
from pipeline.run.rundir import read_config, write_json

# "episodes" is the grid's budget in the preset's unit: completed episodes for the project preset, vector steps
# (the coursework report's "No. of episodes": docs/coursework_preset.md) for the coursework preset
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
    episodes: tuple[int, ...] = BUDGETS["project"]
    """Grid: training budgets; project: completed episodes (default 1000 2000); coursework: vector steps, the report's
    unit (default 50000 100000, its Fig 3 "50000, 10000" read as 50,000 and 100,000: its best model's 100,000). In
    code, build the config with ``config_for(preset)``, which sets them."""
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
        "episodes": cfg.episodes,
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
    settings = dict(preset=cfg.preset, env_id=cfg.env_id, test_episodes=cfg.test_episodes, device=cfg.device)
    check_trials(grid, settings, cfg.seed, blame="--grid " if cfg.grid else "")  # now, not inside a Ray worker
    return grid


def run_trial(config: dict) -> None:
    """Ray Tune's trainable: one A2C run (the recipe as a command), its row written to ``trial.json`` and
    reported once at the end."""
    from ray import tune

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    params = config["params"]
    trial_dir = trial_dir_of(config["sweep_dir"], params)
    settings = dict(config["sweep"], test_episodes=config["test_episodes"], device=config["device"])
    s = run_recipe("a2c_cartpole", trial_config(params, **settings, trial_dir=trial_dir))
    row = trial_row(params, trial_dir, s, time.perf_counter() - t0)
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
        cfg = read_config(cfg.resume, Config, "a2c_sweep", overwrite=True)  # a sweep of another version is refused
        if cfg.episodes is None:  # stored before the budgets were resolved at parsing: the preset's
            cfg = dataclasses.replace(cfg, episodes=BUDGETS[cfg.preset])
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
    return report(cfg, grid, rows, sweep_dir, timing)


def config_for(preset: str = "project", **overrides) -> Config:
    """The sweep's ``Config`` for ``preset``: its budgets in its own unit (:data:`BUDGETS`), then ``overrides``;
    the command line starts from it, so ``--preset coursework`` alone sweeps 50,000 and 100,000 vector steps."""
    if preset not in BUDGETS:
        raise ConfigError(f"--preset must be one of {tuple(BUDGETS)}, got {preset!r}")
    return Config(**{"preset": preset, "episodes": BUDGETS[preset], **overrides})


def defaults(argv) -> Config:
    # an unknown --preset starts from the project's and is then refused by tyro with the choices
    preset = flag_value(argv, "--preset") or "project"
    return config_for(preset if preset in BUDGETS else "project")


if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
