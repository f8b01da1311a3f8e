"""One task of tabular learning (a maze size or a toy-text env), its episode log and its summary entry."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torchrl.envs import RewardSum, StepCounter, TransformedEnv

from pipeline.algos.tabular_td.config import Config, learner_of, manhattan, resumed, validate
from pipeline.envs import make_env
from pipeline.envs.maze import MazeModel, QMazeEnv
from pipeline.envs.maze.layout import manhattan_bound, prim_maze
from pipeline.modules.exploration import epsilon_at
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import Optimum


@dataclass
class Task:
    """One maze size (or the gymnasium env): its MDP, the TorchRL env factory and the layout."""

    mdp: FiniteMDP
    layout: torch.Tensor | None
    size: int | None

    def make_env(self, cfg: Config, num_envs: int, seed: int):
        if self.layout is not None:
            base = QMazeEnv(self.layout, num_envs, move_prob=cfg.move_prob, max_steps=self.mdp.max_steps, seed=seed)
            env = TransformedEnv(base, RewardSum())
            env.append_transform(StepCounter())
            return env
        return make_env(cfg.env_id, num_envs=num_envs, seed=seed)


def make_task(cfg: Config, size: int | None) -> Task:
    """The maze of ``size`` (``None``: the config's gymnasium env) with its transition table."""
    if size is not None:
        layout = prim_maze(size, seed=cfg.maze_seed if cfg.maze_seed is not None else cfg.seed)
        model = MazeModel(layout)
        return Task(FiniteMDP.from_maze(model, cfg.move_prob, cfg.max_steps_factor * size * size), layout, size)
    assert cfg.env_id is not None, "a task without a size is the config's gymnasium env"
    return Task(FiniteMDP.from_gym(cfg.env_id), None, None)


class EpisodeLog:
    """Finished training episodes (up to the budget), logged one by one to TensorBoard."""

    def __init__(self, cfg: Config, logger, tag: str, bar):
        self.cfg, self.logger, self.tag, self.bar = cfg, logger, tag, bar
        self.returns: list[float] = []
        self.lengths: list[int] = []

    def add(self, returns: list, lengths: list) -> None:
        cfg = self.cfg
        for r, n in zip(returns, lengths, strict=False):
            k = len(self.returns)
            if k >= cfg.episodes:
                return
            self.logger.log_scalar(f"train/{self.tag}/episode_return", r, step=k)
            self.logger.log_scalar(f"train/{self.tag}/episode_length", n, step=k)
            self.logger.log_scalar(
                f"train/{self.tag}/epsilon",
                epsilon_at(k, "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay),
                step=k,
            )
            self.returns.append(r)
            self.lengths.append(n)
            self.bar.update(1)

    @property
    def done(self) -> bool:
        return len(self.returns) >= self.cfg.episodes


def initial_value(cfg: Config, task: Task) -> float:
    """Every Q entry's start (the largest, with the Manhattan bound): ``--init``, else the largest reward of the MDP
    with ``optimistic``, else 0."""
    if cfg.init is not None:
        return cfg.init
    return float(task.mdp.reward.max()) if cfg.optimistic else 0.0


def initial_table(cfg: Config, task: Task) -> torch.Tensor:
    """The Q table's start ``[states, actions]``: :func:`initial_value` everywhere, or with ``--optimism manhattan``
    that less ``max(d - 1, 0)`` in a cell ``d`` grid steps from the exit (no path from it is shorter, so
    ``Q*(s, a) <= max reward - (d - 1)``: still optimistic)."""
    S, A = task.mdp.num_states, task.mdp.num_actions
    top = torch.full((S,), initial_value(cfg, task))
    if manhattan(cfg) and task.layout is not None:
        top = manhattan_bound(task.layout, initial_value(cfg, task))
    return top[:, None].expand(S, A).contiguous()


def entry_of(
    cfg: Config,
    task: Task,
    opt: Optimum,
    log: EpisodeLog,
    *,
    score: dict,
    init: float,
    engine: str,
    frames: int,
    train_seconds: float,
    compile_seconds: float,
) -> dict:
    """One task's entry of the summary: the learner, the training figures, the exact score and the optimum."""
    return {
        "size": task.size,
        "env_id": cfg.env_id or "QMaze",
        "engine": engine,
        **learner_of(cfg, init),
        "episodes": len(log.returns),
        "frames": frames,
        "train_seconds": train_seconds,
        "compile_seconds": compile_seconds,
        "steps_per_second": frames / max(train_seconds, 1e-9),
        "avg_steps_per_episode": sum(log.lengths) / len(log.lengths),
        "avg_reward_per_episode": sum(log.returns) / len(log.returns),
        # the cap bounds the averages above (the coursework report had none); an episode that reaches the exit at
        # exactly the cap's step counts too
        "episode_cap": task.mdp.max_steps,
        "capped_episodes": sum(n >= task.mdp.max_steps for n in log.lengths),
        "final_epsilon": epsilon_at(len(log.returns), "exponential", cfg.eps_init, cfg.eps_end, cfg.eps_decay),
        **score,
        **opt.summary(),
    }


def prepare(cfg: Config) -> tuple[Config, list]:
    """The config to run and, with ``--resume``, the sizes already finished; read and checked before anything is
    written."""
    done: list = []
    if cfg.resume is not None:
        cfg, done = resumed(cfg.resume)
    validate(cfg)
    return cfg, done


def tasks_left(cfg: Config, done: list) -> list:
    """The sizes still to run (``[None]`` for a gymnasium env)."""
    return ([None] if cfg.env_id is not None else list(cfg.sizes))[len(done) :]
