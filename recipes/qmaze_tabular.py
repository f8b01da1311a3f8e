"""Tabular Q-learning on the slippery QMaze (or a gymnasium toy-text env), then the exact optimum.

Two engines run the same learner (B agents sharing one Q table, epsilon decayed per finished episode):

- ``collector``: the TorchRL chain, env (B copies) -> Collector -> TD loss -> SGD(lr=alpha) -> logger,
  one update per ``--steps`` steps of every env; any env with a discrete state (FrozenLake, ...).
- ``fused`` (the maze's default with ``q_learning``): :class:`pipeline.tabular.engine.FusedQLearning`,
  policy, maze step and the loss's SGD step fused into one compiled loop, an update at every
  step; ~14 µs per batched step against the chain's ~600 µs.

    python recipes/qmaze_tabular.py                         # size 40, 2,000 episodes, the seed's first setting
    python recipes/qmaze_tabular.py --sizes 15 20 30 40     # the seed's table
    python recipes/qmaze_tabular.py --alpha 0.01 --gamma 0.8   # the seed's second setting
    python recipes/qmaze_tabular.py --env-id FrozenLake-v1
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import torch
from torchrl.collectors import Collector
from torchrl.envs import RewardSum, StepCounter, TransformedEnv

from pipeline.run.cli import run_cli
from pipeline.envs import check_env_id, make_env
from pipeline.envs.maze import QMazeEnv
from pipeline.envs.maze_layout import prim_maze, save_layout
from pipeline.envs.maze_render import draw_maze
from pipeline.run.errors import ConfigError
from pipeline.tabular.engine import FusedQLearning
from pipeline.losses.q_learning import RULES, TabularTDLoss
from pipeline.modules.exploration import epsilon_at
from pipeline.modules.qtable import explorative_policy, greedy_policy, q_value_module
from pipeline.run.config import RunConfig, config_dict, start_run
from pipeline.run.rundir import save_figure, save_torch, write_json, write_text
from pipeline.tabular.dp import (expected_steps, gym_model, maze_model, min_expected_steps, policy_evaluation,
                              uniform_policy, value_iteration)
from pipeline.run.logger import log_metadata, open_logger


@dataclass(frozen=True)
class Config(RunConfig):
    """Tabular TD learning on QMaze sizes (or a gymnasium toy-text env)."""

    sizes: tuple[int, ...] = (40,)
    """Maze sizes to run, one after another."""
    env_id: str | None = None
    """A gymnasium toy-text id (FrozenLake-v1, CliffWalking-v1, Taxi-v3) instead of the maze."""
    episodes: int = 2000
    """Training episodes, counted over all parallel envs."""
    num_envs: int = 100
    """Parallel envs B (at most episodes / 20, so every env completes many episodes)."""
    engine: str = "auto"
    """fused (maze, q_learning), collector (any env and rule), or auto: fused where it applies."""
    steps: int = 8
    """Collector engine: steps per env between updates (frames per batch = num_envs * steps)."""
    fused_steps: int = 256
    """Fused engine: steps per compiled call (it updates at every step)."""
    compile: bool = True
    """Fused engine: compile the loop with torch.compile (False: run it eagerly, same numbers, slower)."""
    alpha: float = 0.1
    """Learning rate of the TD update (SGD lr)."""
    gamma: float = 0.9
    """Discount factor."""
    eps_init: float = 1.0
    """Initial epsilon."""
    eps_decay: float = 0.999
    """Epsilon is multiplied by this once per finished episode."""
    eps_end: float = 0.0
    """Floor of epsilon."""
    rule: str = "q_learning"
    """q_learning, sarsa or double_q."""
    slip: float = 0.6
    """Probability of the intended move in QMaze."""
    max_steps_factor: int = 10
    """Episode cap = factor * size**2 steps (so a run always ends; the seed had none)."""
    eval_episodes: int = 200
    """Greedy episodes for the success rate."""
    maze_seed: int | None = None
    """Seed of the layout (default: --seed)."""


ENGINES = ("auto", "fused", "collector")


def validate(cfg: Config) -> None:
    if cfg.env_id is not None:
        check_env_id(cfg.env_id)
    for size in cfg.sizes:
        if size < 5:
            raise ConfigError(f"--sizes must be >= 5, got {size}")
    if cfg.episodes < 1 or cfg.num_envs < 1 or cfg.steps < 1 or cfg.fused_steps < 1:
        raise ConfigError(f"--episodes, --num-envs, --steps and --fused-steps must be >= 1, got {cfg.episodes}, "
                          f"{cfg.num_envs}, {cfg.steps}, {cfg.fused_steps}")
    if cfg.engine not in ENGINES:
        raise ConfigError(f"--engine must be one of {ENGINES}, got {cfg.engine!r}")
    if cfg.engine == "fused" and (cfg.env_id is not None or cfg.rule != "q_learning"):
        raise ConfigError(f"--engine fused runs q_learning on the maze only (got env {cfg.env_id or 'QMaze'}, "
                          f"rule {cfg.rule!r}); use --engine collector")
    if cfg.num_envs > max(1, cfg.episodes // 20):
        raise ConfigError(f"--num-envs must be at most episodes / 20 = {max(1, cfg.episodes // 20)} so every env "
                          f"completes many episodes, got {cfg.num_envs}")
    if not 0 < cfg.alpha <= 1 or not 0 <= cfg.gamma < 1:
        raise ConfigError(f"--alpha must be in (0, 1] and --gamma in [0, 1), got {cfg.alpha}, {cfg.gamma}")
    if not 0 < cfg.eps_decay <= 1 or not 0 <= cfg.eps_end <= cfg.eps_init <= 1:
        raise ConfigError(f"need 0 < --eps-decay <= 1 and 0 <= --eps-end <= --eps-init <= 1, got "
                          f"{cfg.eps_decay}, {cfg.eps_end}, {cfg.eps_init}")
    if cfg.eval_episodes < 1 or cfg.max_steps_factor < 1:
        raise ConfigError(f"--eval-episodes and --max-steps-factor must be >= 1, got {cfg.eval_episodes}, "
                          f"{cfg.max_steps_factor}")
    if cfg.rule not in RULES:
        raise ConfigError(f"--rule must be one of {RULES}, got {cfg.rule!r}")
    if not 0 <= cfg.slip <= 1:
        raise ConfigError(f"--slip must be in [0, 1], got {cfg.slip}")


def engine_of(cfg: Config) -> str:
    if cfg.engine != "auto":
        return cfg.engine
    return "fused" if cfg.env_id is None and cfg.rule == "q_learning" else "collector"


def make_task(cfg: Config, size: int | None, num_envs: int, seed: int):
    """(env, tabular model, start states, layout) for one maze size or the gymnasium env."""
    if cfg.env_id is None:
        layout = prim_maze(size, seed=cfg.maze_seed if cfg.maze_seed is not None else cfg.seed)
        base = QMazeEnv(layout, num_envs, slip=cfg.slip, max_steps=cfg.max_steps_factor * size * size, seed=seed)
        env = TransformedEnv(base, RewardSum())
        env.append_transform(StepCounter())
        return env, maze_model(base.model, cfg.slip), base.model.entrances, layout
    env = make_env(cfg.env_id, num_envs=num_envs, seed=seed)
    model = gym_model(gym.make(cfg.env_id))
    return env, model, torch.tensor([0]), None


def start_values(V: torch.Tensor, starts: torch.Tensor) -> float:
    """Mean over possible starts ``e`` of the value from ``e`` (in the MDP where ``e`` is the entrance)."""
    if V.ndim == 2:
        return V[torch.arange(len(starts)), starts].mean().item()
    return V[starts].mean().item()


def log_episodes(logger, tag: str, returns: list, lengths: list, new_r: list, new_n: list, cfg: Config) -> None:
    """Append finished episodes (up to the budget) and log return, length and epsilon of each."""
    for r, n in zip(new_r, new_n):
        k = len(returns)
        if k >= cfg.episodes:
            return
        logger.log_scalar(f"{tag}/return", r, step=k)
        logger.log_scalar(f"{tag}/length", n, step=k)
        logger.log_scalar(f"{tag}/epsilon", epsilon_at(k, "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay),
                          step=k)
        returns.append(r), lengths.append(n)


def train_collector(cfg: Config, env, qmodule, logger, tag: str):
    """The TorchRL chain: Collector -> TabularTDLoss -> SGD(lr=alpha) -> logger."""
    policy = explorative_policy(qmodule, cfg.eps_init, cfg.eps_end, cfg.eps_decay)
    explore = policy[-1]
    loss_module = TabularTDLoss(qmodule, cfg.gamma, cfg.rule, seed=cfg.seed)
    optim = torch.optim.SGD(qmodule.parameters(), lr=cfg.alpha)
    collector = Collector(env, policy, frames_per_batch=cfg.num_envs * cfg.steps, total_frames=-1,
                          auto_register_policy_transforms=False)
    returns, lengths, frames = [], [], 0
    for data in collector:
        losses = loss_module(data)
        optim.zero_grad(set_to_none=True)
        losses["loss_td"].backward()
        optim.step()
        frames += data.numel()
        done = data["next", "done"].squeeze(-1)
        if done.any():
            finished_r = data["next", "episode_reward"].squeeze(-1)[done].tolist()
            log_episodes(logger, tag, returns, lengths, finished_r,
                         data["next", "step_count"].squeeze(-1)[done].tolist(), cfg)
            explore.step(len(finished_r))
        logger.log_scalar(f"{tag}/td_error", losses["td_error"].item(), step=frames)
        if len(returns) >= cfg.episodes:
            break
    collector.shutdown()
    return returns, lengths, frames


def train_fused(cfg: Config, maze: QMazeEnv, qmodule, logger, tag: str):
    """The same learner with policy, step and TD update fused in one compiled loop."""
    engine = FusedQLearning(maze.model, qmodule.module.tables.data[0], num_envs=cfg.num_envs, alpha=cfg.alpha,
                            gamma=cfg.gamma, slip=cfg.slip, max_steps=maze.max_steps, eps_init=cfg.eps_init,
                            eps_end=cfg.eps_end, decay=cfg.eps_decay, seed=cfg.seed,
                            steps_per_call=cfg.fused_steps, compile=cfg.compile)
    compile_seconds = engine.compile_now()
    returns, lengths, frames = [], [], 0
    while len(returns) < cfg.episodes:
        batch = engine.run_call(cfg.episodes)
        frames += int(batch["frames"])
        log_episodes(logger, tag, returns, lengths, batch["episode_reward"].tolist(),
                     batch["step_count"].tolist(), cfg)
        logger.log_scalar(f"{tag}/td_error", batch["td_error"].item(), step=frames)
    return returns, lengths, frames, compile_seconds, engine


@dataclass
class Optimum:
    """What the exact solvers say of a task, computed once: ``V*`` (per entrance variant), the
    uniform random policy's value, and the fewest-expected-steps policy."""

    V_star: torch.Tensor
    optimal_value: float
    random_value: float
    fewest_policy: torch.Tensor
    optimal_expected_steps: float
    vstar_greedy_expected_steps: float
    fewest_steps_policy_gap: float

    def summary(self) -> dict:
        return {"optimal_value": self.optimal_value, "random_value": self.random_value,
                "optimal_expected_steps": self.optimal_expected_steps,
                "vstar_greedy_expected_steps": finite_or_none(self.vstar_greedy_expected_steps),
                "fewest_steps_policy_gap": self.fewest_steps_policy_gap}


def steps_text(x) -> str:
    return "inf" if x is None else f"{x:,.1f}"


def finite_or_none(x: float):
    return x if math.isfinite(x) else None


def normalised_gap(optimal: float, value: float, random: float) -> float:
    """``(V*(start) - V(start)) / (V*(start) - V_random(start))``."""
    return (optimal - value) / (optimal - random) if optimal != random else 0.0


def solve_optimum(model, starts: torch.Tensor, gamma: float) -> Optimum:
    V_star, Q_star, _ = value_iteration(model, gamma)
    num_states, num_actions = Q_star.shape[-2:]
    optimal = start_values(V_star, starts)
    random_v = start_values(policy_evaluation(model, uniform_policy(num_states, num_actions), gamma), starts)
    steps_min, fewest = min_expected_steps(model)
    vstar_greedy = (Q_star.mean(0) if Q_star.ndim == 3 else Q_star).argmax(-1)  # one policy for all entrances
    fewest_v = start_values(policy_evaluation(model, fewest, gamma), starts)
    return Optimum(V_star, optimal, random_v, fewest, steps_min[starts].mean().item(),
                   expected_steps(model, vstar_greedy)[starts].mean().item(),
                   normalised_gap(optimal, fewest_v, random_v))


def score_policy(model, starts: torch.Tensor, opt: Optimum, policy: torch.Tensor, gamma: float) -> dict:
    """Exact value from the start, normalised gap and expected steps of a deterministic policy."""
    value = start_values(policy_evaluation(model, policy, gamma), starts)
    steps = expected_steps(model, policy)[starts].mean().item()
    return {"greedy_value": value, "normalised_gap": normalised_gap(opt.optimal_value, value, opt.random_value),
            "greedy_expected_steps": finite_or_none(steps)}


def greedy_success(cfg: Config, size: int | None, qmodule) -> float:
    """Success rate of the greedy policy over ``cfg.eval_episodes`` episodes through TorchRL
    (one per env copy, seed + 1): reached the goal (FrozenLake: with a positive reward) before the cap."""
    eval_env, *_ = make_task(cfg, size, cfg.eval_episodes, cfg.seed + 1)
    with torch.no_grad():
        roll = eval_env.rollout(10**9, greedy_policy(qmodule), break_when_any_done=False, break_when_all_done=True)
    eval_env.close(raise_if_closed=False)
    done = roll["next", "done"].squeeze(-1)
    first = done.float().argmax(-1)
    idx = torch.arange(done.shape[0])
    success = roll["next", "terminated"].squeeze(-1)[idx, first]
    if cfg.env_id is not None:
        success = success & (roll["next", "reward"].squeeze(-1)[idx, first] > 0)
    return success.float().mean().item()


def greedy_episode(cfg: Config, layout: torch.Tensor, qmodule) -> tuple[list[int], str]:
    """One greedy episode in a single QMaze (seed + 1), at most ``4 * size**2`` steps: the cells
    visited and the text rendering where it ended."""
    cap = 4 * layout.shape[0] ** 2
    env = QMazeEnv(layout, slip=cfg.slip, max_steps=cap, seed=cfg.seed + 1)
    with torch.no_grad():
        roll = env.rollout(cap, greedy_policy(qmodule))
    text = env.render_text()
    env.close(raise_if_closed=False)
    return [int(roll["observation"][0])] + roll["next", "observation"].tolist(), text


def run_one(cfg: Config, size: int | None, run, logger, tag: str) -> dict:
    # Create env, Q-table, policies
    env, model, starts, layout = make_task(cfg, size, cfg.num_envs, cfg.seed)
    num_states = int(env.observation_spec["observation"].n)
    num_actions = int(env.action_spec.n)
    qmodule = q_value_module(num_states, num_actions, num_tables=2 if cfg.rule == "double_q" else 1)

    # Train until cfg.episodes episodes have finished over all envs
    engine = engine_of(cfg)
    t0 = time.perf_counter()
    if engine == "fused":  # train_seconds leaves out the one-off compilation, reported beside it
        returns, lengths, frames, compile_seconds, fused = train_fused(cfg, env.base_env, qmodule, logger, tag)
        engine = "fused" if fused.compiled else "fused (eager)"
    else:
        returns, lengths, frames = train_collector(cfg, env, qmodule, logger, tag)
        compile_seconds = 0.0
    train_seconds = time.perf_counter() - t0 - compile_seconds

    # Greedy evaluation (the fused engine's own loop for the maze, TorchRL's rollout otherwise)
    # and the exact comparison with the optimum
    Q = qmodule.module.values
    greedy = Q.argmax(-1)
    if engine.startswith("fused"):
        success = fused.evaluate_greedy(cfg.eval_episodes, seed=cfg.seed + 1)["success"].float().mean().item()
    else:
        success = greedy_success(cfg, size, qmodule)
    opt = solve_optimum(model, starts, cfg.gamma)
    entry = {
        "size": size, "env_id": cfg.env_id or "QMaze", "engine": engine, "episodes": len(returns), "frames": frames,
        "train_seconds": train_seconds, "compile_seconds": compile_seconds, "steps_per_second": frames / train_seconds,
        "avg_steps_per_episode": sum(lengths) / len(lengths), "avg_reward_per_episode": sum(returns) / len(returns),
        "final_epsilon": epsilon_at(len(returns), "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay),
        "greedy_success_rate": success, **score_policy(model, starts, opt, greedy, cfg.gamma), **opt.summary(),
    }

    # Save the table, layout, renderings
    out = run.dir / tag
    save_torch(out / "q_table.pt", qmodule.module.tables.detach())
    if layout is not None:
        save_layout(layout, out / "layout.txt")
        path, text = greedy_episode(cfg, layout, qmodule)
        write_text(out / "maze.txt", text + "\n")
        values = Q.max(-1).values
        fig = draw_maze(layout, values=values, policy=greedy, entrances=starts, title=f"learned (size {size})")
        save_figure(fig, out / "learned_policy.png")
        opt_values = opt.V_star.mean(0) if opt.V_star.ndim == 2 else opt.V_star
        fig = draw_maze(layout, values=opt_values, policy=opt.fewest_policy, entrances=starts,
                        title=f"optimum: V* and fewest-steps policy (size {size})")
        save_figure(fig, out / "optimal_policy.png")
        save_figure(draw_maze(layout, path=path, title="a greedy episode"), out / "greedy_path.png")
    env.close(raise_if_closed=False)
    return entry


def main(cfg: Config) -> dict:
    validate(cfg)
    run = start_run(cfg, "qmaze_tabular")
    torch.set_num_threads(1)
    logger = open_logger(run.dir)
    log_metadata(logger, run.record, config_dict(cfg))
    items = [None] if cfg.env_id is not None else list(cfg.sizes)
    runs = []
    for size in items:
        tag = cfg.env_id or f"size{size}"
        runs.append(run_one(cfg, size, run, logger, tag))
    logger.experiment.close()
    summary = {"config": config_dict(cfg), "runs": runs}
    write_json(run.dir / "summary.json", summary)
    print(f"alpha {cfg.alpha}, gamma {cfg.gamma}, epsilon decay {cfg.eps_decay} per episode, {cfg.rule}, "
          f"{cfg.num_envs} envs")
    print(f"{'task':>12} {'episodes':>8} {'avg steps':>10} {'avg reward':>11} {'train s':>8} {'success':>8} "
          f"{'V greedy':>9} {'V*':>9} {'V random':>9} {'gap':>6} {'E[steps]':>9} {'fewest':>8} {'V*-greedy':>10}")
    for r in runs:
        print(f"{r['size'] or r['env_id']:>12} {r['episodes']:>8} {r['avg_steps_per_episode']:>10.1f} "
              f"{r['avg_reward_per_episode']:>11.1f} {r['train_seconds']:>8.1f} {r['greedy_success_rate']:>8.1%} "
              f"{r['greedy_value']:>9.3f} {r['optimal_value']:>9.3f} {r['random_value']:>9.3f} "
              f"{r['normalised_gap']:>6.3f} {steps_text(r['greedy_expected_steps']):>9} "
              f"{r['optimal_expected_steps']:>8.1f} {steps_text(r['vstar_greedy_expected_steps']):>10}")
    print("E[steps]: expected steps to the end from the start (greedy policy; fewest possible; V*'s own greedy "
          "policy, which at a low gamma need not head for the exit)")
    print(f"run directory: {run.dir}")
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
