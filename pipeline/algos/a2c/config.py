"""A2C's config: its fields, the per-env defaults and presets, the checks, the budget and the
learning-rate schedule.

    >>> config_for("Pendulum-v1").optimizer
    'adam'
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

from pipeline.algos.protocol import ProtocolConfig, validate_protocol
from pipeline.algos.record import TrainingRecord
from pipeline.algos.session import Budget
from pipeline.envs import action_kind, require_vector_observation
from pipeline.envs.memory import rollout_needs
from pipeline.modules.actor_critic import check_networks
from pipeline.run.errors import ConfigError
from pipeline.run.resources import device_of, require
from pipeline.run.rundir import read_config

RECIPE = "a2c_cartpole"
LrSchedule = Literal["constant", "linear"]
Optimizer = Literal["adam", "rmsprop"]
CriticLoss = Literal["l2", "l1", "smooth_l1"]
Activation = Literal["tanh", "relu", "elu"]  # the keys of pipeline.modules.actor_critic.ACTIVATIONS


@dataclass(frozen=True)
class Config(ProtocolConfig):
    """A2C on a discrete-action gymnasium env (CartPole-v1 by default)."""

    num_envs: int = 64
    """Parallel env copies in the collector (64: benchmarks/study_a2c_defaults.py, docs/benchmarks.md)."""
    steps: int = 5
    """Rollout length per update (frames per batch = num_envs * steps)."""
    preset: Literal["project", "coursework"] = "project"
    """project: the tuned defaults (per env id: ENV_DEFAULTS); coursework: the coursework report's Task 3 A2C (Adam
    at a constant 0.003, one shared hidden layer of 128 relu with two heads, clip 0.1, eps 1e-8, 24 envs, 5 steps,
    entropy 0.01, critic 1.0, 100,000 vector steps, no early stop). Flags given beside it win."""
    frames: int = 500_000
    """Budget in frames (env steps over all copies)."""
    episodes: int | None = None
    """Budget in completed training episodes instead of frames."""
    vector_steps: int | None = None
    """Budget in steps of the vector env instead of frames: each steps all num_envs copies, so it is num_envs
    frames. The unit of the coursework report's "No. of episodes" (docs/coursework_preset.md)."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 1.0
    """GAE lambda; 1.0 is the classic n-step A2C advantage."""
    normalize_advantage: bool = False
    """Standardise each batch's advantages (GAE's ``average_gae``); A2C's classic form does not."""
    lr: float = 1.2e-2
    """Learning rate (1.2e-2 with 64 envs and RMSprop's eps 1e-3 on CartPole: the studies in docs/benchmarks.md,
    benchmarks/study_a2c_stability.py and study_a2c_defaults.py). Config's defaults are
    CartPole's (Acrobot runs them too, untuned); the recipe's --env-id brings ENV_DEFAULTS (in Python:
    config_for(env_id))."""
    lr_schedule: LrSchedule = "linear"
    """constant, or linear: annealed to 0 at the end of the budget (in the budget's unit, frames or episodes; a
    frame budget shorter than --lr-horizon anneals over the horizon instead)."""
    lr_horizon: int = 500_000
    """Linear schedule with a frame (or vector-step) budget: the rate reaches 0 at the larger of the budget and
    this many frames, so a short budget learns at the pace of a 500,000-frame one instead of losing half its rate
    by mid-run (100,000 frames: the last model held on 5 of 10 seeds annealed over the budget, docs/benchmarks.md,
    "A2C's last model"); 0: always over the budget. Episode budgets anneal over their episodes."""
    optimizer: Optimizer = "rmsprop"
    """adam or rmsprop."""
    optim_eps: float = 1e-3
    """Epsilon of Adam / RMSprop: the gradient scale below which the step stops being normalised. 1e-3 sits above
    the actor's per-parameter gradient (~1e-5 after clipping), so that once CartPole is solved and the advantages
    are noise, the actor's steps shrink with its gradient instead of staying lr-sized (1e-5, SB3's, let a solved
    policy random-walk away: docs/benchmarks.md, "A2C's last model")."""
    max_grad_norm: float = 0.5
    """Gradient clipping by global norm."""
    entropy_coef: float = 0.0
    """Entropy bonus coefficient (0, as rl-baselines3-zoo's CartPole A2C)."""
    critic_coef: float = 0.5
    """Critic loss coefficient."""
    critic_loss: CriticLoss = "l2"
    """Critic loss: l2, l1 or smooth_l1."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of actor and critic."""
    activation: Activation = "tanh"
    """tanh, relu or elu."""
    shared: bool = False
    """One trunk for actor and critic."""
    reward_scale: float = 1.0
    """The learner sees reward x this (TorchRL's RewardScaling on each batch: returns are reported
    unscaled)."""
    log_std_init: float = 0.0
    """Continuous actions: the initial log of the TanhNormal's state-independent scale."""
    loc_bound: float | None = 2.5
    """Continuous actions: the TanhNormal's location before the squash stays within +-this (TorchRL's tanh_loc;
    None: unbounded)."""
    compile: bool = False
    """torch.compile the actor and critic networks (forward and backward: collection, GAE and loss all use
    them), as TorchRL's sota A2C script compiles its update. Off by default: on 2 CPU cores it gains nothing
    and costs seconds of compiling (docs/benchmarks.md). A compile that fails at build time (a warm-up forward
    and backward) warns and runs eager; one that fails later, at a first call of another shape, raises."""
    log_every: int = 10
    """Log the training scalars every this many updates: their means over those updates (1: every update)."""
    checkpoint_every: int = 500
    """Checkpoint every this many updates (and at the end; 0: end only)."""
    resume: Path | None = None
    """Continue the run in this directory from its checkpoint (other fields are read from it)."""


# Defaults that differ per env id, from the studies in docs/benchmarks.md (CartPole's are Config's own)
ENV_DEFAULTS = {
    "Pendulum-v1": {
        "steps": 8,
        "gamma": 0.9,
        "gae_lambda": 0.9,
        "optimizer": "adam",
        "lr": 1e-3,
        "optim_eps": 1e-5,  # the study's: Adam at Pendulum's rate, not CartPole's RMSprop eps
        "reward_scale": 0.1,
        "frames": 2_000_000,
        "eval_every": 100_000,
    },
}


# The coursework report's Task 3 A2C, as its text and Fig 3 / Fig 5 read (docs/coursework_preset.md says
# where each value comes from): Adam (eps 1e-8, "the default"), a constant 0.003, one hidden layer of 128 with the
# actor and critic as two heads on it (PyTorch's actor-critic example, which the report says its code followed:
# relu), clip 0.1, 24 envs, 5 steps, gamma 0.99, the n-step advantage, its best budget of 100,000 "episodes"
# (vector steps) and no early stop. Silent in the report, taken from Lapan's A2C (the book it follows for its
# metrics, whose clip 0.1 it keeps): entropy coefficient 0.01, critic coefficient 1 (MSE).
PRESETS = {
    "project": {},
    "coursework": {
        "optimizer": "adam",
        "lr": 0.003,
        "lr_schedule": "constant",
        "optim_eps": 1e-8,
        "max_grad_norm": 0.1,
        "hidden": (128,),
        "shared": True,
        "activation": "relu",
        "num_envs": 24,
        "steps": 5,
        "gamma": 0.99,
        "gae_lambda": 1.0,
        "normalize_advantage": False,
        "entropy_coef": 0.01,
        "critic_coef": 1.0,
        "critic_loss": "l2",
        "vector_steps": 100_000,
        "early_stop": 0,
        "eval_every": 100_000,
    },
}


def config_for(env_id: str, preset: str = "project", **overrides) -> Config:
    """``Config`` with ``env_id``'s own defaults (:data:`ENV_DEFAULTS`, for the project preset), the preset's
    values, then ``overrides``; the recipe's command line starts from it, so ``--env-id Pendulum-v1`` alone runs
    Pendulum's defaults and ``--preset coursework --lr 0.001`` the report's A2C at another rate.

    Examples:
        >>> config_for("Pendulum-v1", seed=3).gamma
        0.9
        >>> config_for("CartPole-v0", "coursework").optimizer, config_for("CartPole-v1", "coursework", lr=1e-3).lr
        ('adam', 0.001)
    """
    if preset not in PRESETS:
        raise ConfigError(f"preset must be one of {tuple(PRESETS)}, got {preset!r}", "preset")
    own = ENV_DEFAULTS.get(env_id, {}) if preset == "project" else {}
    return Config(**{"env_id": env_id, **own, **PRESETS[preset], "preset": preset, **overrides})


def budget_frames(cfg: Config) -> int:
    """The frame budget: ``vector_steps * num_envs`` with a vector-step budget, else ``frames`` (an episode budget
    stops on episodes, whatever this says)."""
    return cfg.vector_steps * cfg.num_envs if cfg.vector_steps else cfg.frames


def budget(cfg: Config) -> Budget:
    """When the run ends: ``episodes`` with an episode budget, else the frame budget (:func:`budget_frames`)."""
    return Budget(frames=budget_frames(cfg), episodes=cfg.episodes)


def budget_text(cfg: Config) -> str:
    if cfg.episodes:
        return f"{cfg.episodes} episodes"
    if cfg.vector_steps:
        return f"{cfg.vector_steps:,} vector steps ({budget_frames(cfg):,} frames)"
    return f"{cfg.frames:,} frames"


def validate(cfg: Config) -> None:
    """Refuse a bad config with a :class:`ConfigError` naming the value and the rule."""
    validate_protocol(cfg)
    positive = {"num_envs": cfg.num_envs, "steps": cfg.steps, "frames": cfg.frames}
    for name, value in positive.items():
        if value < 1:
            raise ConfigError(f"{name} must be >= 1, got {value}", name)
    if cfg.log_every < 1:
        raise ConfigError(f"log_every must be >= 1, got {cfg.log_every}", "log_every")
    if cfg.checkpoint_every < 0:
        raise ConfigError(f"checkpoint_every must be >= 0, got {cfg.checkpoint_every}", "checkpoint_every")
    if cfg.lr_horizon < 0:
        raise ConfigError(f"lr_horizon must be >= 0 frames, got {cfg.lr_horizon}", "lr_horizon")
    if not 0 < cfg.max_grad_norm < float("inf") or not 0 < cfg.optim_eps < float("inf"):  # NaN fails both
        raise ConfigError(
            f"max_grad_norm and optim_eps must be finite and > 0, got {cfg.max_grad_norm}, {cfg.optim_eps}",
            "max_grad_norm",
            "optim_eps",
        )
    if not (0 <= cfg.entropy_coef < float("inf")) or not (0 <= cfg.critic_coef < float("inf")):
        raise ConfigError(
            f"entropy_coef and critic_coef must be finite and >= 0, got {cfg.entropy_coef}, {cfg.critic_coef}",
            "entropy_coef",
            "critic_coef",
        )
    for name in ("episodes", "vector_steps"):
        if getattr(cfg, name) is not None and getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    if cfg.episodes is not None and cfg.vector_steps is not None:
        raise ConfigError(
            f"give one budget: episodes {cfg.episodes} and vector_steps {cfg.vector_steps} were both "
            "given (vector_steps None or episodes None)",
            "episodes",
            "vector_steps",
        )
    if cfg.preset not in PRESETS:
        raise ConfigError(f"preset must be one of {tuple(PRESETS)}, got {cfg.preset!r}", "preset")
    if not 0 < cfg.lr < 1:
        raise ConfigError(f"lr must be in (0, 1), got {cfg.lr}", "lr")
    if not 0 <= cfg.gamma <= 1 or not 0 <= cfg.gae_lambda <= 1:
        raise ConfigError(
            f"gamma and gae_lambda must be in [0, 1], got {cfg.gamma}, {cfg.gae_lambda}", "gamma", "gae_lambda"
        )
    for name, choice, allowed in (
        ("optimizer", cfg.optimizer, get_args(Optimizer)),
        ("critic_loss", cfg.critic_loss, get_args(CriticLoss)),
        ("lr_schedule", cfg.lr_schedule, get_args(LrSchedule)),
    ):
        if choice not in allowed:
            raise ConfigError(f"{name} must be one of {allowed}, got {choice!r}", name)
    require_vector_observation(cfg.env_id, "A2C's networks")
    if cfg.preset == "coursework" and action_kind(cfg.env_id) == "continuous":
        raise ConfigError(
            f"preset coursework is the report's A2C for discrete actions (a softmax over actions "
            f"on a shared trunk); {cfg.env_id!r} has continuous ones: use preset project",
            "preset",
        )
    continuous = action_kind(cfg.env_id) == "continuous"
    check_networks(cfg.hidden, cfg.activation, cfg.shared, continuous, env_id=repr(cfg.env_id))
    if not 0 < cfg.reward_scale < float("inf"):
        raise ConfigError(f"reward_scale must be finite and > 0, got {cfg.reward_scale}", "reward_scale")
    if not -20 <= cfg.log_std_init <= 5:
        raise ConfigError(f"log_std_init must be in [-20, 5], got {cfg.log_std_init}", "log_std_init")
    if not (cfg.loc_bound is None or 0 < cfg.loc_bound <= 20):
        raise ConfigError(f"loc_bound must be in (0, 20] or None (unbounded), got {cfg.loc_bound}", "loc_bound")
    check_memory(cfg)


def check_memory(cfg: Config) -> None:
    """Refuse a run whose envs, batch or evaluation would need more memory than is available (an estimate from
    the env's spaces and the sizes: ``pipeline.run.resources``), before any of it is taken."""
    batch = cfg.num_envs * cfg.steps
    label = f"num_envs {cfg.num_envs} x steps {cfg.steps} ({batch:,} frames a batch)"
    needs = rollout_needs(
        cfg.env_id,
        envs=("num_envs", cfg.num_envs),
        batch=(("num_envs", "steps"), batch, label),
        hidden=cfg.hidden,
        backend=cfg.backend,
        eval_episodes=cfg.eval_episodes,
        test_episodes=cfg.test_episodes,
    )
    require(needs, device_of(cfg.device))


def resumed_config(run_dir: Path) -> Config:
    """The config stored in a run directory, for ``--resume`` (a run of another version is refused)."""
    return read_config(run_dir, Config, "a2c_cartpole")


def lr_at(cfg: Config, record: TrainingRecord) -> float:
    """The learning rate after ``record``'s progress: constant, or linear to 0 over the budget in its own
    unit (episodes when the budget is ``--episodes``, frames otherwise: over the larger of the frame budget and
    ``lr_horizon``)."""
    if cfg.lr_schedule == "constant":
        return cfg.lr
    if cfg.episodes:
        done = record.episodes / cfg.episodes
    else:
        done = record.frames / max(budget_frames(cfg), cfg.lr_horizon)
    return cfg.lr * max(0.0, 1.0 - done)
