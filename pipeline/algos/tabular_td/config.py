"""Tabular learning's config: its fields, the presets (``presets.py``) resolved into them before parsing, the checks.

>>> config_for("coursework").gamma, config_for("solve", sizes=(9, 100)).episodes_per_size
(0.9, (500, 2000))
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from pipeline.algos.tabular_td.memory import check_sizes
from pipeline.algos.tabular_td.presets import PRESETS
from pipeline.envs import check_env_id
from pipeline.losses.q_learning import RULES, Rule
from pipeline.run.cli import flag_value, flag_values
from pipeline.run.config import RunConfig
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import read_config
from pipeline.tabular.mdp import TOY_TEXT

RECIPE = "qmaze_tabular"
Engine = Literal["auto", "fused", "collector"]
ENGINES: tuple[str, ...] = get_args(Engine)
MAX_SIZE = 500  # the coursework report's largest; what fits below it is the memory estimate's (memory.py)


@dataclass(frozen=True)
class Config(RunConfig):
    """Tabular TD learning on QMaze sizes (or a gymnasium toy-text env); its defaults are the solve preset's
    (:func:`config_for` gives another preset's)."""

    preset: Literal["solve", "coursework", "fig2.2"] = "solve"
    """solve (gamma 1: the fewest expected steps; optimistic, Dyna-Q n=8), coursework (the report's Fig 2.1) or
    fig2.2 (its Fig 2.2)."""
    sizes: tuple[int, ...] = (40,)
    """Maze sizes to run, one after another (preset: solve 40; coursework and fig2.2 15 20 30 40)."""
    env_id: str | None = None
    """A gymnasium toy-text id (FrozenLake-v1, FrozenLake8x8-v1, CliffWalking-v1, Taxi-v4) instead of the maze."""
    episodes: int = 500
    """Training episodes per size, counted over all parallel envs (preset: solve 500, toy-text 2000; coursework
    2000; fig2.2 500)."""
    episodes_per_size: tuple[int, ...] | None = (800,)
    """Episodes of each of --sizes in order, instead of --episodes (preset, without --episodes: solve max(500,
    20 x size); fig2.2 2000 at sizes 15 and 20, 500 above)."""
    num_envs: int = 100
    """Parallel envs B (at most --episodes)."""
    engine: Engine = "auto"
    """fused (q_learning, any finite MDP), collector (the TorchRL chain, every rule), or auto (fused if it applies)."""
    steps: int = 8
    """Collector engine: steps per env between updates (frames per batch = num_envs * steps)."""
    fused_steps: int = 256
    """Fused engine: steps per compiled call (it updates at every step)."""
    compile: Literal["auto", "on", "off"] = "auto"
    """Fused engine: auto lets it compile its loop with torch.compile once its eager calls have cost what
    compiling would and what is left can pay for it (toy-text and the size-40 maze stay eager, size 100
    compiles); on: compile from the start; off: always eager (the same numbers)."""
    alpha: float = 0.1
    """Learning rate of the TD update (SGD lr; preset 0.1; fig2.2 0.01)."""
    gamma: float = 1.0
    """Discount factor in (0, 1] (preset: solve 1, undiscounted, toy-text 0.99; coursework 0.9; fig2.2 0.8)."""
    eps_init: float = 0.5
    """Initial epsilon (preset: solve 0.5, toy-text 1.0; coursework and fig2.2 1.0)."""
    eps_decay: float = 0.999
    """Epsilon is multiplied by this once per finished episode."""
    eps_end: float = 0.0
    """Floor of epsilon."""
    rule: Rule = "q_learning"
    """q_learning, sarsa or double_q."""
    optimistic: bool = True
    """Start every Q entry at the largest reward of the MDP, so untried actions look best (preset: solve)."""
    optimism: Literal["flat", "manhattan"] = "flat"
    """With --optimistic on the maze: flat, every entry at the largest reward; manhattan, that less (d - 1) in a
    cell d steps from the exit by the grid (an admissible bound, as A*'s heuristic: the learner knows the grid and
    the exit's cell, not the walls), so it tries the way toward the exit first (preset: solve manhattan; toy-text
    envs flat)."""
    init: float | None = None
    """A fixed initial value of every Q entry instead (None: optimistic's, else 0)."""
    bonus: float = 0.0
    """beta of the count-based exploration bonus beta / sqrt(n(s, a)) (0: none)."""
    planning: int = 8
    """Dyna-Q planning updates per real step and env on the learned model (preset: solve 8; coursework, fig2.2 0)."""
    replay: bool = False
    """Fused engine with planning: the first planning update of each env's step replays its own path of the block
    backward on the learned model (preset: solve; toy-text and the TorchRL chain draw every update at random)."""
    solve_every: int = 0
    """Fused engine: every N blocks the table is set to the exact optimum of the model learned so far (policy
    iteration on the outcome counts, an optimistic pseudo-outcome at the initial values; the true table never
    used), so that a dead end's cost reaches its entrance at once (preset: solve 8; 0: never)."""
    model_slots: int = 8
    """Dyna-Q: distinct next states the model keeps per (state, action)."""
    move_prob: float = 0.6
    """Probability of the intended move in QMaze, the coursework report's "slip" (else one of the 3 others)."""
    max_steps_factor: int = 10
    """Episode cap = factor * size**2 steps (so a run always ends; the coursework report had none)."""
    maze_seed: int | None = None
    """Seed of the layout (default: --seed)."""
    progress: bool = True
    """Show a progress bar (on a terminal only)."""
    video: bool = False
    """Draw each size's greedy episode (the one of maze.txt) to <size>/video.gif, one frame per visited cell."""
    resume: Path | None = None
    """Continue the run in this directory: the sizes it finished are kept, the rest run (other fields read from it)."""


PROGRESS = "runs_done.json"  # the finished sizes' entries, written after each size


def resumed(run_dir: Path) -> tuple[Config, list]:
    """The stored config and the finished sizes of a run directory; read before anything is written."""
    cfg = read_config(run_dir, Config, "qmaze_tabular", overwrite=True)
    try:
        done = json.loads((Path(run_dir) / PROGRESS).read_text()) if (Path(run_dir) / PROGRESS).exists() else []
    except (OSError, ValueError):
        raise ConfigError(f"resume {str(run_dir)!r}: {PROGRESS} is not readable", "resume") from None
    return cfg, done


def config_for(preset: str = "solve", env_id: str | None = None, **overrides: Any) -> Config:
    """``Config`` of ``preset`` (its toy-text values with ``env_id``), then ``overrides``; the recipe's command
    line starts from it, so every field is concrete before parsing and a flag wins. A size's budget comes from the
    preset (solve: max(500, 20 x size); fig2.2: the report's per-size episodes) unless ``episodes`` or
    ``episodes_per_size`` is given.

    >>> config_for("fig2.2", sizes=(15, 30)).episodes_per_size, config_for("fig2.2", episodes=20).episodes_per_size
    ((2000, 500), None)
    """
    if preset not in PRESETS:
        raise ConfigError(f"preset must be one of {tuple(PRESETS)}, got {preset!r}", "preset")
    p = PRESETS[preset]

    def value(name: str) -> Any:  # the preset's value, its toy-text variant with a gymnasium env
        return p.get(f"toy_text_{name}", p[name]) if env_id else p[name]

    sizes = tuple(overrides.get("sizes", p["sizes"]))
    per_size = None
    if env_id is None and "episodes" not in overrides and ("size_episodes" in p or "episodes_per_side" in p):
        per_size = tuple(
            p.get("size_episodes", {}).get(s, max(p["episodes"], p.get("episodes_per_side", 0) * s)) for s in sizes
        )
    fields = {
        "preset": preset,
        "env_id": env_id,
        "sizes": sizes,
        "episodes": value("episodes"),
        "episodes_per_size": per_size,
        **{
            name: value(name)
            for name in ("gamma", "alpha", "planning", "replay", "solve_every", "eps_init", "optimistic", "optimism")
        },
    }
    return Config(**{**fields, **overrides})


def _finite(name: str, value: float, low: float, high: float, low_open=False, high_open=False) -> None:
    ok = (
        math.isfinite(value)
        and (value > low if low_open else value >= low)
        and (value < high if high_open else value <= high)
    )
    if not ok:
        lo, hi = "(" if low_open else "[", ")" if high_open else "]"
        raise ConfigError(f"{name} must be in {lo}{low}, {high}{hi}, got {value}", name)


def validate(cfg: Config) -> None:
    """Refuse a bad (resolved) config with one :class:`ConfigError` naming the value and the rule."""
    if cfg.env_id is not None:
        check_env_id(cfg.env_id)
        if cfg.env_id not in TOY_TEXT:
            raise ConfigError(
                f"env_id must be a toy-text env with a transition table, one of {TOY_TEXT}, got {cfg.env_id!r}",
                "env_id",
            )
    if not cfg.sizes:
        raise ConfigError("sizes needs at least one size", "sizes")
    for size in cfg.sizes:
        if not 5 <= size <= MAX_SIZE:
            raise ConfigError(f"sizes must be in [5, {MAX_SIZE}] (the coursework report's max), got {size}", "sizes")
    for name in ("episodes", "num_envs", "steps", "fused_steps", "max_steps_factor", "model_slots"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    for name in ("planning", "solve_every"):
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name} must be >= 0, got {getattr(cfg, name)}", name)
    if cfg.episodes_per_size is not None:
        if cfg.env_id is not None or len(cfg.episodes_per_size) != len(cfg.sizes):
            raise ConfigError(
                f"episodes_per_size needs one budget per maze size ({len(cfg.sizes)}, no env_id), "
                f"got {len(cfg.episodes_per_size)}",
                "episodes_per_size",
                "env_id",
            )
        if min(cfg.episodes_per_size) < 1:
            raise ConfigError(f"episodes_per_size must be >= 1, got {min(cfg.episodes_per_size)}", "episodes_per_size")
    per_size = cfg.episodes_per_size
    least = ("the least of episodes_per_size", min(per_size)) if per_size else ("episodes", cfg.episodes)
    if cfg.num_envs > least[1]:
        raise ConfigError(f"num_envs must be at most {least[0]} = {least[1]}, got {cfg.num_envs}", "num_envs")
    if cfg.compile not in ("auto", "on", "off"):
        raise ConfigError(f"compile must be one of ('auto', 'on', 'off'), got {cfg.compile!r}", "compile")
    if cfg.engine not in ENGINES:
        raise ConfigError(f"engine must be one of {ENGINES}, got {cfg.engine!r}", "engine")
    if cfg.rule not in RULES:
        raise ConfigError(f"rule must be one of {RULES}, got {cfg.rule!r}", "rule")
    if cfg.engine == "fused" and cfg.rule != "q_learning":
        raise ConfigError(f"engine fused runs q_learning only (got rule {cfg.rule!r}); use engine collector", "engine")
    if cfg.rule != "q_learning" and cfg.planning > 0:
        raise ConfigError(f"planning runs with q_learning only (got rule {cfg.rule!r}); use planning 0", "planning")
    _finite("alpha", cfg.alpha, 0, 1, low_open=True)
    _finite("gamma", cfg.gamma, 0, 1)
    _finite("eps_decay", cfg.eps_decay, 0, 1, low_open=True)
    _finite("eps_init", cfg.eps_init, 0, 1)
    _finite("eps_end", cfg.eps_end, 0, cfg.eps_init)
    _finite("bonus", cfg.bonus, 0, 1e12)
    _finite("move_prob", cfg.move_prob, 0, 1)
    if cfg.init is not None:
        _finite("init", cfg.init, -1e12, 1e12)
    if cfg.optimism not in ("flat", "manhattan") or (cfg.optimism == "manhattan" and cfg.env_id is not None):
        raise ConfigError(
            f"optimism must be flat or manhattan (the maze only: it needs the exit's cell), got {cfg.optimism!r}"
            + (f" with env_id {cfg.env_id!r}" if cfg.env_id else ""),
            "optimism",
        )
    if cfg.maze_seed is not None and not 0 <= cfg.maze_seed < 2**63:
        raise ConfigError(f"maze_seed must be in [0, 2**63), got {cfg.maze_seed}", "maze_seed")
    if cfg.env_id is None:
        check_sizes(cfg.sizes, cfg.model_slots, cfg.planning)


def at_size(cfg: Config, size: int | None) -> Config:
    """The (resolved) config one size runs with: its own episode budget where ``episodes_per_size`` gives one."""
    if cfg.episodes_per_size is None or size is None:
        return cfg
    return dataclasses.replace(cfg, episodes=cfg.episodes_per_size[list(cfg.sizes).index(size)])


def engine_of(cfg: Config) -> str:
    if cfg.engine != "auto":
        return cfg.engine
    return "fused" if cfg.rule == "q_learning" else "collector"


def replays(cfg: Config) -> bool:
    """Whether the planning replays each env's path backward (the fused engine's, with planning)."""
    return cfg.replay and cfg.planning > 0 and engine_of(cfg) == "fused"


def solves_every(cfg: Config) -> int:
    """Blocks between exact solves of the learned model (the fused engine's; 0: none)."""
    return cfg.solve_every if engine_of(cfg) == "fused" else 0


def manhattan(cfg: Config) -> bool:
    """Whether the table starts at the Manhattan bound (optimistic, no fixed ``init``, the maze)."""
    return cfg.optimistic and cfg.init is None and cfg.optimism == "manhattan" and cfg.env_id is None


def learner_of(cfg: Config, init: float) -> dict:
    """The learner's name and options, as the summary records them."""
    name = {"q_learning": "Q-learning", "sarsa": "SARSA", "double_q": "Double Q-learning"}[cfg.rule]
    if cfg.planning:
        name = f"Dyna-Q (n={cfg.planning}{', backward replay' if replays(cfg) else ''})"
    if solves_every(cfg):
        name += f", the learned model solved every {solves_every(cfg)} blocks"
    start = f"initial value {init:g}"
    if manhattan(cfg):
        start = f"initial values {init:g} - (Manhattan distance to the exit - 1)"
    extras = [start] + ([f"count bonus {cfg.bonus:g}"] if cfg.bonus else [])
    return {
        "learner": f"{name}, " + ", ".join(extras),
        "learner_options": {
            "rule": cfg.rule,
            "init": init,
            "optimism": cfg.optimism if cfg.optimistic and cfg.init is None else None,
            "bonus": cfg.bonus,
            "planning": cfg.planning,
            "replay": replays(cfg),
            "solve_every": solves_every(cfg),
            "alpha": cfg.alpha,
            "gamma": cfg.gamma,
            "eps_decay": cfg.eps_decay,
            "eps_end": cfg.eps_end,
        },
    }


def command_line_defaults(argv: list[str] | None) -> Config:
    """The config ``recipes/qmaze_tabular.py``'s command line starts from: the preset's values (their toy-text
    variants with ``--env-id``), a size's budget following the preset for the ``--sizes`` asked unless
    ``--episodes`` is given; the flags given beside them win."""
    sizes = flag_values(argv, "--sizes")
    given: dict[str, Any] = {"sizes": tuple(int(s) for s in sizes)} if sizes and all(s.isdigit() for s in sizes) else {}
    if flag_value(argv, "--episodes") is not None:
        given["episodes"] = Config.episodes  # a flat budget: the flag's value replaces it
    return config_for(flag_value(argv, "--preset") or Config.preset, flag_value(argv, "--env-id", "--env_id"), **given)
