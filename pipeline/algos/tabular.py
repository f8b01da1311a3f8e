"""Tabular TD learning on the QMaze (or a gymnasium toy-text env), judged by the exact optimum.

What ``python recipes/qmaze_tabular.py`` does is one call here:

    >>> from pipeline.algos import tabular
    >>> summary = tabular.train(tabular.Config(sizes=(15,), out=Path("runs/maze")))   # doctest: +SKIP

Two presets. ``solve`` (the default) learns a policy that reaches the exit on a near-shortest path:
gamma 0.99, optimistic initial values (the largest reward of the MDP) and Dyna-Q with 8 planning
updates per real step on a learned outcome-count model. ``coursework`` is the coursework report's
setting (alpha 0.1, gamma 0.9, epsilon decayed 0.999 per episode, 2,000 episodes, sizes 15-40),
under which the optimum itself does not head for the exit (the report says why, with numbers).

Two engines run the same learner (B agents sharing one table): ``fused``
(:class:`~pipeline.tabular.engine.TabularEngine`, Q-learning with its options on any finite MDP)
and ``collector`` (the TorchRL chain: env -> Collector -> TD loss -> SGD -> logger, then Dyna's
planning loss; every rule).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.envs import RewardSum, StepCounter, TransformedEnv

from pipeline.envs import check_env_id, make_env
from pipeline.envs.maze import MazeModel, QMazeEnv
from pipeline.envs.maze_layout import prim_maze, save_layout
from pipeline.envs.maze_render import draw_maze
from pipeline.losses.dyna import DynaPlanningLoss
from pipeline.losses.q_learning import RULES, TabularTDLoss
from pipeline.modules.dyna import DynaModel, VisitCounts
from pipeline.modules.exploration import epsilon_at
from pipeline.modules.qtable import explorative_policy, q_value_module
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.progress import progress
from pipeline.run.rundir import release_lock, save_figure, save_torch, write_json, write_text
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import TOY_TEXT, FiniteMDP
from pipeline.tabular.scoring import Optimum, greedy_path, score_policy, solve_optimum

RECIPE = "qmaze_tabular"
ENGINES = ("auto", "fused", "collector")
MAX_SIZE = 200  # 40,000 states: the exact solvers and a [S, 4, K] table stay well inside memory here
PRESETS = {
    "solve": {"sizes": (40,), "episodes": 500, "toy_text_episodes": 2000, "gamma": 0.99, "alpha": 0.1, "optimistic": True, "planning": 8},
    "coursework": {"sizes": (15, 20, 30, 40), "episodes": 2000, "toy_text_episodes": 2000, "gamma": 0.9, "alpha": 0.1, "optimistic": False,
                   "planning": 0},
}


@dataclass(frozen=True)
class Config(RunConfig):
    """Tabular TD learning on QMaze sizes (or a gymnasium toy-text env). Fields left at None take the preset's value."""

    preset: str = "solve"
    """solve (gamma 0.99, optimistic init, Dyna-Q n=8, 500 episodes, size 40) or coursework (the report's setting)."""
    sizes: tuple[int, ...] | None = None
    """Maze sizes to run, one after another (preset: solve 40; coursework 15 20 30 40)."""
    env_id: str | None = None
    """A gymnasium toy-text id (FrozenLake-v1, FrozenLake8x8-v1, CliffWalking-v1, Taxi-v4) instead of the maze."""
    episodes: int | None = None
    """Training episodes, counted over all parallel envs (preset: solve 500 in the maze, 2000 in toy-text; coursework 2000)."""
    num_envs: int = 100
    """Parallel envs B (at most --episodes)."""
    engine: str = "auto"
    """fused (q_learning, any finite MDP), collector (the TorchRL chain, every rule), or auto: fused where it applies."""
    steps: int = 8
    """Collector engine: steps per env between updates (frames per batch = num_envs * steps)."""
    fused_steps: int = 256
    """Fused engine: steps per compiled call (it updates at every step)."""
    compile: bool = True
    """Fused engine: compile the loop with torch.compile (False: run it eagerly, same numbers, slower)."""
    alpha: float | None = None
    """Learning rate of the TD update (SGD lr; preset 0.1)."""
    gamma: float | None = None
    """Discount factor (preset: solve 0.99; coursework 0.9)."""
    eps_init: float = 1.0
    """Initial epsilon."""
    eps_decay: float = 0.999
    """Epsilon is multiplied by this once per finished episode."""
    eps_end: float = 0.0
    """Floor of epsilon."""
    rule: str = "q_learning"
    """q_learning, sarsa or double_q."""
    init: float | None = None
    """Initial value of every Q entry (default: the preset's; solve: the largest reward of the MDP, optimistic)."""
    bonus: float = 0.0
    """beta of the count-based exploration bonus beta / sqrt(n(s, a)) (0: none)."""
    planning: int | None = None
    """Dyna-Q planning updates per real step and env on the learned model (preset: solve 8; coursework 0)."""
    model_slots: int = 8
    """Dyna-Q: distinct next states the model keeps per (state, action)."""
    slip: float = 0.6
    """Probability of the intended move in QMaze."""
    max_steps_factor: int = 10
    """Episode cap = factor * size**2 steps (so a run always ends; the coursework report had none)."""
    maze_seed: int | None = None
    """Seed of the layout (default: --seed)."""
    progress: bool = True
    """Show a progress bar (on a terminal only)."""
    resume: Path | None = None
    """Continue the run in this directory: the sizes it finished are kept, the rest run (other fields read from it)."""


PROGRESS = "runs_done.json"  # the finished sizes' entries, written after each size


def resumed(run_dir: Path) -> tuple[Config, list]:
    """The stored config and the finished sizes of a run directory; read before anything is written."""
    try:
        stored = json.loads((Path(run_dir) / "config.json").read_text())["config"]
        done = json.loads((Path(run_dir) / PROGRESS).read_text()) if (Path(run_dir) / PROGRESS).exists() else []
        fields = {f.name for f in dataclasses.fields(Config)}
        stored = {k: (tuple(v) if isinstance(v, list) else v) for k, v in stored.items() if k in fields}
        cfg = Config(**{**stored, "out": Path(run_dir), "resume": Path(run_dir), "overwrite": True})
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(f"--resume {str(run_dir)!r} is not a readable qmaze_tabular run (config.json)") from None
    return cfg, done


def resolve(cfg: Config) -> Config:
    """``cfg`` with every None field taken from its preset (the resolved config is what runs and is stored)."""
    if cfg.preset not in PRESETS:
        raise ConfigError(f"--preset must be one of {tuple(PRESETS)}, got {cfg.preset!r}")
    p = PRESETS[cfg.preset]
    return dataclasses.replace(
        cfg, sizes=p["sizes"] if cfg.sizes is None else tuple(cfg.sizes),
        episodes=(p["toy_text_episodes"] if cfg.env_id else p["episodes"]) if cfg.episodes is None else cfg.episodes,
        gamma=p["gamma"] if cfg.gamma is None else cfg.gamma, alpha=p["alpha"] if cfg.alpha is None else cfg.alpha,
        planning=p["planning"] if cfg.planning is None else cfg.planning)


def _finite(name: str, value: float, low: float, high: float, low_open=False, high_open=False) -> None:
    ok = math.isfinite(value) and (value > low if low_open else value >= low) and \
        (value < high if high_open else value <= high)
    if not ok:
        lo, hi = "(" if low_open else "[", ")" if high_open else "]"
        raise ConfigError(f"--{name} must be in {lo}{low}, {high}{hi}, got {value}")


def validate(cfg: Config) -> None:
    """Refuse a bad (resolved) config with one :class:`ConfigError` naming the value and the rule."""
    if cfg.env_id is not None:
        check_env_id(cfg.env_id)
        if cfg.env_id not in TOY_TEXT:
            raise ConfigError(f"--env-id must be a toy-text env with a transition table, one of {TOY_TEXT}, "
                              f"got {cfg.env_id!r}")
    if not cfg.sizes:
        raise ConfigError("--sizes needs at least one size")
    for size in cfg.sizes:
        if not 5 <= size <= MAX_SIZE:
            raise ConfigError(f"--sizes must be in [5, {MAX_SIZE}], got {size}")
    for name in ("episodes", "num_envs", "steps", "fused_steps", "max_steps_factor", "model_slots"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(cfg, name)}")
    if cfg.planning < 0:
        raise ConfigError(f"--planning must be >= 0, got {cfg.planning}")
    if cfg.num_envs > cfg.episodes:
        raise ConfigError(f"--num-envs must be at most --episodes = {cfg.episodes}, got {cfg.num_envs}")
    if cfg.engine not in ENGINES:
        raise ConfigError(f"--engine must be one of {ENGINES}, got {cfg.engine!r}")
    if cfg.rule not in RULES:
        raise ConfigError(f"--rule must be one of {RULES}, got {cfg.rule!r}")
    if cfg.engine == "fused" and cfg.rule != "q_learning":
        raise ConfigError(f"--engine fused runs q_learning only (got rule {cfg.rule!r}); use --engine collector")
    if cfg.rule != "q_learning" and cfg.planning > 0:
        raise ConfigError(f"--planning runs with q_learning only (got rule {cfg.rule!r}); use --planning 0")
    _finite("alpha", cfg.alpha, 0, 1, low_open=True)
    _finite("gamma", cfg.gamma, 0, 1, high_open=True)
    _finite("eps-decay", cfg.eps_decay, 0, 1, low_open=True)
    _finite("eps-init", cfg.eps_init, 0, 1)
    _finite("eps-end", cfg.eps_end, 0, cfg.eps_init)
    _finite("bonus", cfg.bonus, 0, 1e12)
    _finite("slip", cfg.slip, 0, 1)
    if cfg.init is not None:
        _finite("init", cfg.init, -1e12, 1e12)
    if cfg.maze_seed is not None and not 0 <= cfg.maze_seed < 2**63:
        raise ConfigError(f"--maze-seed must be in [0, 2**63), got {cfg.maze_seed}")


def engine_of(cfg: Config) -> str:
    if cfg.engine != "auto":
        return cfg.engine
    return "fused" if cfg.rule == "q_learning" else "collector"


def learner_of(cfg: Config, init: float) -> dict:
    """The learner's name and options, as the summary records them."""
    name = {"q_learning": "Q-learning", "sarsa": "SARSA", "double_q": "Double Q-learning"}[cfg.rule]
    if cfg.planning:
        name = f"Dyna-Q (n={cfg.planning})"
    extras = [f"initial value {init:g}"] + ([f"count bonus {cfg.bonus:g}"] if cfg.bonus else [])
    return {"learner": f"{name}, " + ", ".join(extras),
            "learner_options": {"rule": cfg.rule, "init": init, "bonus": cfg.bonus, "planning": cfg.planning,
                                "alpha": cfg.alpha, "gamma": cfg.gamma, "eps_decay": cfg.eps_decay,
                                "eps_end": cfg.eps_end}}


@dataclass
class Task:
    """One maze size (or the gymnasium env): its MDP, the TorchRL env factory and the layout."""

    mdp: FiniteMDP
    layout: torch.Tensor | None
    size: int | None

    def make_env(self, cfg: Config, num_envs: int, seed: int):
        if self.layout is not None:
            base = QMazeEnv(self.layout, num_envs, slip=cfg.slip, max_steps=self.mdp.max_steps, seed=seed)
            env = TransformedEnv(base, RewardSum())
            env.append_transform(StepCounter())
            return env
        return make_env(cfg.env_id, num_envs=num_envs, seed=seed)


def make_task(cfg: Config, size: int | None) -> Task:
    if cfg.env_id is None:
        layout = prim_maze(size, seed=cfg.maze_seed if cfg.maze_seed is not None else cfg.seed)
        model = MazeModel(layout)
        return Task(FiniteMDP.from_maze(model, cfg.slip, cfg.max_steps_factor * size * size), layout, size)
    return Task(FiniteMDP.from_gym(cfg.env_id), None, None)


class EpisodeLog:
    """Finished training episodes (up to the budget), logged one by one to TensorBoard."""

    def __init__(self, cfg: Config, logger, tag: str, bar):
        self.cfg, self.logger, self.tag, self.bar = cfg, logger, tag, bar
        self.returns, self.lengths = [], []

    def add(self, returns: list, lengths: list) -> None:
        cfg = self.cfg
        for r, n in zip(returns, lengths):
            k = len(self.returns)
            if k >= cfg.episodes:
                return
            self.logger.log_scalar(f"train/{self.tag}/episode_return", r, step=k)
            self.logger.log_scalar(f"train/{self.tag}/episode_length", n, step=k)
            self.logger.log_scalar(f"train/{self.tag}/epsilon",
                                   epsilon_at(k, "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay), step=k)
            self.returns.append(r), self.lengths.append(n)
            self.bar.update(1)

    @property
    def done(self) -> bool:
        return len(self.returns) >= self.cfg.episodes


def train_collector(cfg: Config, task: Task, qmodule, log: EpisodeLog) -> int:
    """The TorchRL chain: Collector -> TabularTDLoss -> SGD(lr=alpha), then with Dyna-Q ``steps`` rounds of
    ``planning * num_envs`` expected updates (DynaPlanningLoss, SGD lr=1). Returns the frames."""
    env = task.make_env(cfg, cfg.num_envs, cfg.seed)
    S, A = task.mdp.num_states, task.mdp.num_actions
    policy = explorative_policy(qmodule, cfg.eps_init, cfg.eps_end, cfg.eps_decay)
    visits = VisitCounts(S, A) if cfg.bonus > 0 else None
    loss_module = TabularTDLoss(qmodule, cfg.gamma, cfg.rule, seed=cfg.seed, bonus=cfg.bonus, visits=visits)
    optim = torch.optim.SGD(qmodule.parameters(), lr=cfg.alpha)
    model = DynaModel(S, A, cfg.model_slots) if cfg.planning else None
    planner = DynaPlanningLoss(qmodule, model, cfg.gamma, cfg.bonus, visits) if cfg.planning else None
    plan_optim = torch.optim.SGD(qmodule.parameters(), lr=1.0)
    rng = torch.Generator().manual_seed(cfg.seed)
    collector = Collector(env, policy, frames_per_batch=cfg.num_envs * cfg.steps, total_frames=-1,
                          auto_register_policy_transforms=False)
    frames = 0
    for data in collector:
        if visits is not None:
            visits.update(data)
        losses = loss_module(data)
        optim.zero_grad(set_to_none=True)
        losses["loss_td"].backward()
        optim.step()
        if model is not None:
            model.update(data)
            for _ in range(cfg.steps):
                planned = model.sample_pairs(torch.rand(cfg.planning * cfg.num_envs, generator=rng))
                plan_optim.zero_grad(set_to_none=True)
                planner(planned)["loss_planning"].backward()
                plan_optim.step()
        frames += data.numel()
        done = data["next", "done"].squeeze(-1)
        if done.any():
            log.add(data["next", "episode_reward"].squeeze(-1)[done].tolist(),
                    data["next", "step_count"].squeeze(-1)[done].tolist())
            policy[-1].step(int(done.sum()))
        log.logger.log_scalar(f"loss/{log.tag}/td_error", losses["td_error"].item(), step=frames)
        if log.done:
            break
    collector.shutdown()
    env.close(raise_if_closed=False)
    return frames


def train_fused(cfg: Config, task: Task, table: torch.Tensor, log: EpisodeLog) -> tuple[int, float, bool]:
    """The same learner on the fused engine. Returns (frames, compile seconds, compiled?)."""
    engine = TabularEngine(task.mdp, table, num_envs=cfg.num_envs, alpha=cfg.alpha, gamma=cfg.gamma,
                           eps_init=cfg.eps_init, eps_end=cfg.eps_end, decay=cfg.eps_decay, bonus=cfg.bonus,
                           planning=cfg.planning, model_slots=cfg.model_slots, seed=cfg.seed,
                           steps_per_call=cfg.fused_steps, compile=cfg.compile)
    compile_seconds = engine.compile_now()
    frames = 0
    while not log.done:
        batch = engine.run_call(cfg.episodes)
        frames += int(batch["frames"])
        log.add(batch["episode_reward"].tolist(), batch["step_count"].tolist())
        log.logger.log_scalar(f"loss/{log.tag}/td_error", batch["td_error"].item(), step=frames)
    return frames, compile_seconds, engine.compiled


def run_one(cfg: Config, task: Task, opt: Optimum, run_dir: Path, logger) -> dict:
    """Train on one task, score the greedy policy exactly, save the table and pictures."""
    tag = cfg.env_id or f"size{task.size}"
    init = cfg.init if cfg.init is not None else (float(task.mdp.reward.max()) if PRESETS[cfg.preset]["optimistic"]
                                                  else 0.0)
    qmodule = q_value_module(task.mdp.num_states, task.mdp.num_actions, num_tables=2 if cfg.rule == "double_q" else 1,
                             init=init)
    engine = engine_of(cfg)
    bar = progress(total=cfg.episodes, desc=tag, unit="ep", enabled=cfg.progress)
    log = EpisodeLog(cfg, logger, tag, bar)
    t0 = time.perf_counter()
    if engine == "fused":  # train_seconds leaves out the one-off compilation, reported beside it
        frames, compile_seconds, compiled = train_fused(cfg, task, qmodule.module.tables.data[0], log)
        engine = "fused" if compiled else "fused (eager)"
    else:
        frames, compile_seconds = train_collector(cfg, task, qmodule, log), 0.0
    train_seconds = time.perf_counter() - t0 - compile_seconds
    bar.close()

    greedy = qmodule.module.values.argmax(-1)
    score = score_policy(task.mdp, opt, greedy, cfg.gamma)
    for name in ("greedy_success_rate", "normalised_gap", "greedy_expected_steps"):
        logger.log_scalar(f"eval/{tag}/{name}", score[name], step=len(log.returns))
    entry = {
        "size": task.size, "env_id": cfg.env_id or "QMaze", "engine": engine, **learner_of(cfg, init),
        "episodes": len(log.returns), "frames": frames, "train_seconds": train_seconds,
        "compile_seconds": compile_seconds, "steps_per_second": frames / max(train_seconds, 1e-9),
        "avg_steps_per_episode": sum(log.lengths) / len(log.lengths),
        "avg_reward_per_episode": sum(log.returns) / len(log.returns),
        "final_epsilon": epsilon_at(len(log.returns), "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay),
        **score, **opt.summary(),
    }
    save_outputs(cfg, task, opt, qmodule, greedy, run_dir / tag)
    return entry


def save_outputs(cfg: Config, task: Task, opt: Optimum, qmodule, greedy: torch.Tensor, out: Path) -> None:
    save_torch(out / "q_table.pt", qmodule.module.tables.detach())
    if task.layout is None:
        return
    size, starts = task.size, task.mdp.starts
    save_layout(task.layout, out / "layout.txt")
    cap = min(4 * size * size, int(5 * opt.optimal_expected_steps) + 50)  # the picture's episode, bounded
    path = greedy_path(task.mdp, greedy, cap, seed=cfg.seed + 1)
    write_text(out / "maze.txt", render_path(task.layout, path) + "\n")
    values = qmodule.module.values.max(-1).values
    save_figure(draw_maze(task.layout, values=values, policy=greedy, entrances=starts, title=f"learned (size {size})"),
                out / "learned_policy.png")
    opt_values = opt.V_star.mean(0) if opt.V_star.ndim == 2 else opt.V_star
    save_figure(draw_maze(task.layout, values=opt_values, policy=opt.fewest_policy, entrances=starts,
                          title=f"optimum: V* and fewest-steps policy (size {size})"), out / "optimal_policy.png")
    save_figure(draw_maze(task.layout, path=path, title=f"a greedy episode ({len(path) - 1} steps)"),
                out / "greedy_path.png")


def render_path(layout: torch.Tensor, path: list[int]) -> str:
    """The maze as text with the episode's cells as ``*``, its start ``I`` and its end ``A``."""
    chars = {0: ".", 1: "#", 3: "O", 4: "T"}
    n = layout.shape[0]
    grid = [[chars.get(v, ".") for v in row] for row in layout.tolist()]
    for s in path[1:-1]:
        grid[s // n][s % n] = "*"
    grid[path[0] // n][path[0] % n] = "I"
    grid[path[-1] // n][path[-1] % n] = "A"
    return "\n".join("".join(row) for row in grid)


def why_gamma(r: dict, gamma: float) -> str:
    """One sentence, with the numbers, on whether the discount heads for the exit."""
    if r["size"] is None:
        return ""
    worth = r["size"] ** 2 * gamma ** r["optimal_expected_steps"]
    vg = r["vstar_greedy_expected_steps"]
    if vg is not None and vg <= 1.01 * r["optimal_expected_steps"]:
        return (f"size {r['size']}: at gamma {gamma} V*'s own greedy policy is the fewest-steps path "
                f"({vg:,.1f} expected steps), so learning V* solves the maze.")
    return (f"size {r['size']}: at gamma {gamma} the exit's {r['size'] ** 2:,} points, {r['optimal_expected_steps']:.0f} "
            f"expected steps away, are worth {r['size'] ** 2:,} x {gamma}^{r['optimal_expected_steps']:.0f} = "
            f"{worth:.1e} at the entrance, so V* barely points at the exit: its own greedy policy needs "
            f"{'inf' if vg is None else f'{vg:,.0f}'} expected steps against {r['optimal_expected_steps']:.1f} "
            f"for the fewest-steps policy (use gamma 0.99, the solve preset).")


def train(cfg: Config) -> dict:
    """Run every size (or the gymnasium env) as configured; returns the summary (also ``summary.json``)."""
    done = []
    if cfg.resume is not None:
        cfg, done = resumed(cfg.resume)
    cfg = resolve(cfg)
    validate(cfg)
    run = start_run(cfg, RECIPE)
    torch.set_num_threads(1)
    # one compiled engine per size: keep dynamo from falling back to eager after its default 8
    torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 4 * len(cfg.sizes) + 8)
    logger = open_logger(run.dir)
    if not done:
        log_metadata(logger, run.record, config_dict(cfg))
    runs = list(done)
    for size in ([None] if cfg.env_id is not None else list(cfg.sizes))[len(done):]:
        task = make_task(cfg, size)
        opt = solve_optimum(task.mdp, cfg.gamma)
        runs.append(run_one(cfg, task, opt, run.dir, logger))
        write_json(run.dir / PROGRESS, runs)  # a killed run resumes at the next size
    logger.experiment.close()
    summary = {"config": config_dict(cfg), "runs": runs,
               "why_gamma": [s for s in (why_gamma(r, cfg.gamma) for r in runs) if s]}
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    return {**summary, "run_dir": str(run.dir)}


def steps_text(x) -> str:
    return "inf" if x is None else f"{x:,.1f}"


def report(summary: dict) -> str:
    """The printed table: training figures, the greedy policy's exact figures against the optimum."""
    c = summary["config"]
    lines = [f"preset {c['preset']}: {summary['runs'][0]['learner']}; alpha {c['alpha']}, gamma {c['gamma']}, "
             f"epsilon decay {c['eps_decay']} per episode, {c['num_envs']} envs",
             f"{'task':>14} {'episodes':>8} {'avg steps':>10} {'train s':>8} {'compile s':>9} {'success':>8} "
             f"{'gap':>6} {'E[steps]':>9} {'fewest':>8} {'optimal success':>15}"]
    for r in summary["runs"]:
        lines.append(f"{r['size'] or r['env_id']:>14} {r['episodes']:>8} {r['avg_steps_per_episode']:>10.1f} "
                     f"{r['train_seconds']:>8.1f} {r['compile_seconds']:>9.1f} {r['greedy_success_rate']:>8.1%} "
                     f"{r['normalised_gap']:>6.3f} {steps_text(r['greedy_expected_steps']):>9} "
                     f"{r['optimal_expected_steps']:>8.1f} {r['optimal_success']:>15.1%}")
    lines.append("success, E[steps]: exact, for the greedy policy within the episode cap; gap: normalised value gap "
                 "to V* from the start; fewest: the fewest expected steps any policy needs")
    lines += summary["why_gamma"]
    lines.append(f"run directory: {summary['run_dir']}")
    return "\n".join(lines)
