"""DQN's config: its fields, the per-env defaults, the checks (numbers, the replay buffer's memory) and the budget.

>>> config_for("CartPole-v1").double
False
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from pipeline.algos.protocol import ProtocolConfig, validate_protocol
from pipeline.algos.session import Budget
from pipeline.envs import action_kind, require_vector_observation
from pipeline.envs.memory import BATCH_COPIES, frame_bytes, rollout_needs
from pipeline.run.errors import ConfigError
from pipeline.run.resources import Need, device_of, require
from pipeline.run.rundir import read_config

RECIPE = "dqn_cartpole"
TdLoss = Literal["l2", "l1", "smooth_l1"]
LrSchedule = Literal["constant", "linear"]
Activation = Literal["tanh", "relu", "elu"]  # the keys of pipeline.modules.actor_critic.ACTIVATIONS


@dataclass(frozen=True)
class Config(ProtocolConfig):
    """DQN (``--double``: Double DQN) on a discrete-action gymnasium env (CartPole-v1 by default). Acrobot-v1 and
    MountainCar-v0 run CartPole's defaults, untuned and not measured; MountainCar-v0 is not expected to solve at
    them (docs/benchmarks.md, "DQN on CartPole-v1")."""

    frames: int = 100_000
    """Budget in frames (env steps over all copies)."""
    num_envs: int = 8
    """Parallel env copies in the collector."""
    frames_per_batch: int = 256
    """Frames collected between two rounds of gradient steps (SB3's train_freq; a multiple of num_envs)."""
    gradient_steps: int = 32
    """Gradient steps after each batch (SB3's gradient_steps)."""
    batch_size: int = 256
    """Transitions sampled from the replay buffer per gradient step."""
    buffer_size: int = 100_000
    """Replay buffer capacity in transitions (TorchRL's LazyTensorStorage: allocated at the first batch)."""
    learning_starts: int = 1_000
    """Frames collected before the first gradient step."""
    gamma: float = 0.99
    """Discount factor."""
    lr: float = 2.3e-3
    """Adam's learning rate (rl-zoo's CartPole-v1 DQN)."""
    lr_schedule: LrSchedule = "linear"
    """constant, or linear: annealed to 0 at the end of the frame budget (with epsilon over 8,000 frames the last
    model held on 4 of 5 study seeds, 2 of 5 at a constant rate: docs/benchmarks.md, "DQN on CartPole-v1")."""
    max_grad_norm: float = 10.0
    """Gradient clipping by global norm (SB3's DQN default)."""
    td_loss: TdLoss = "smooth_l1"
    """Distance between Q(s, a) and the TD target: smooth_l1 (Huber, as SB3's DQN), l2 or l1."""
    double: bool = False
    """Double DQN: the next action from the online network, its value from the target network."""
    target_update_interval: int = 32
    """Copy the online network into the target network every this many gradient steps (TorchRL's HardUpdate)."""
    tau: float | None = None
    """Soft target updates instead (TorchRL's SoftUpdate: target <- (1 - tau) target + tau online, every step)."""
    eps_init: float = 1.0
    """Exploration: epsilon at the start (TorchRL's EGreedyModule)."""
    eps_end: float = 0.04
    """Exploration: epsilon after the annealing."""
    exploration_frames: int = 8_000
    """Exploration: frames over which epsilon falls linearly from eps_init to eps_end (rl-zoo's 8,000)."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the Q network."""
    activation: Activation = "relu"
    """tanh, relu or elu."""
    log_every: int = 10
    """Log the training scalars every this many batches: their means over those batches (1: every batch)."""
    checkpoint_every: int = 50
    """Checkpoint (the replay buffer included) every this many batches (and at the end; 0: end only)."""
    resume: Path | None = None
    """Continue the run in this directory from its checkpoint (other fields are read from it)."""


# Defaults that differ per env id (CartPole's are Config's own; Acrobot-v1 and MountainCar-v0 run them untuned)
ENV_DEFAULTS: dict[str, dict] = {}


def config_for(env_id: str, **overrides) -> Config:
    """``Config`` with ``env_id``'s own defaults (:data:`ENV_DEFAULTS`), then ``overrides``: the recipe's command
    line starts from it.

    Examples:
        >>> config_for("Acrobot-v1", seed=3).env_id
        'Acrobot-v1'
    """
    return Config(**{"env_id": env_id, **ENV_DEFAULTS.get(env_id, {}), **overrides})


def budget(cfg: Config) -> Budget:
    return Budget(frames=cfg.frames)


def lr_at(cfg: Config, frames: int) -> float:
    """Adam's learning rate after ``frames`` frames: ``cfg.lr``, or with the linear schedule ``cfg.lr`` times the
    budget's fraction left.

    Examples:
        >>> lr_at(Config(lr=1e-3, lr_schedule="linear", frames=1_000), 250)
        0.00075
    """
    if cfg.lr_schedule == "constant":
        return cfg.lr
    return cfg.lr * max(0.0, 1.0 - frames / cfg.frames)


def _finite(name: str, value: float, low: float, high: float, low_open: bool = False) -> None:
    inside = low < value <= high if low_open else low <= value <= high
    if not (math.isfinite(value) and inside):
        raise ConfigError(f"{name} must be in {'(' if low_open else '['}{low}, {high}], got {value}", name)


def validate(cfg: Config) -> None:
    """Refuse a bad config with a :class:`ConfigError` naming the value and the rule."""
    validate_protocol(cfg)
    for name in ("frames", "num_envs", "frames_per_batch", "gradient_steps", "batch_size", "buffer_size"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    for name in ("learning_starts", "exploration_frames", "checkpoint_every"):
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name} must be >= 0, got {getattr(cfg, name)}", name)
    for name in ("log_every", "target_update_interval"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    if cfg.frames_per_batch % cfg.num_envs:
        raise ConfigError(
            f"frames_per_batch must be a multiple of num_envs {cfg.num_envs}, got {cfg.frames_per_batch}",
            "frames_per_batch",
        )
    _finite("gamma", cfg.gamma, 0, 1)
    _finite("lr", cfg.lr, 0, 1, low_open=True)
    if not (math.isfinite(cfg.max_grad_norm) and cfg.max_grad_norm > 0):
        raise ConfigError(f"max_grad_norm must be finite and > 0, got {cfg.max_grad_norm}", "max_grad_norm")
    if cfg.tau is not None:
        _finite("tau", cfg.tau, 0, 1, low_open=True)
    _finite("eps_init", cfg.eps_init, 0, 1)
    _finite("eps_end", cfg.eps_end, 0, cfg.eps_init if math.isfinite(cfg.eps_init) else 1)
    for name, choice, allowed in (
        ("td_loss", cfg.td_loss, get_args(TdLoss)),
        ("lr_schedule", cfg.lr_schedule, get_args(LrSchedule)),
        ("activation", cfg.activation, get_args(Activation)),
    ):
        if choice not in allowed:
            raise ConfigError(f"{name} must be one of {allowed}, got {choice!r}", name)
    if not cfg.hidden or min(cfg.hidden) < 1:
        raise ConfigError(f"hidden must be positive widths, got {list(cfg.hidden)}", "hidden")
    if action_kind(cfg.env_id) != "discrete":
        raise ConfigError(f"env_id must have discrete actions for DQN's argmax, got {cfg.env_id!r}", "env_id")
    require_vector_observation(cfg.env_id, "DQN's Q network")
    check_memory(cfg)


def replay_bytes(cfg: Config) -> float:
    """Bytes the full replay buffer holds: ``buffer_size`` transitions (observation and next observation, action,
    reward, the done flags, step counts and returns) at a collected frame's size (``pipeline.envs.memory``)."""
    return cfg.buffer_size * frame_bytes(cfg.env_id) / BATCH_COPIES


def check_memory(cfg: Config) -> None:
    """Refuse a run whose replay buffer, envs, batch or evaluations would need more memory than is available
    (an estimate from the env's spaces and the sizes), before any of it is taken."""
    needs = rollout_needs(
        cfg.env_id,
        envs=("num_envs", cfg.num_envs),
        batch=(("frames_per_batch",), cfg.frames_per_batch, f"frames_per_batch {cfg.frames_per_batch}"),
        hidden=cfg.hidden,
        backend=cfg.backend,
        eval_episodes=cfg.eval_episodes,
        test_episodes=cfg.test_episodes,
    )
    buffer = replay_bytes(cfg)
    needs.append(
        Need(
            f"a replay buffer of {cfg.buffer_size:,} transitions",
            ("buffer_size",),
            buffer,
            f"buffer_size {cfg.buffer_size:,}",
        )
    )
    require(needs, device_of(cfg.device))


def resumed_config(run_dir: Path) -> Config:
    """The config stored in a run directory, for ``--resume``."""
    return read_config(run_dir, Config, RECIPE)
