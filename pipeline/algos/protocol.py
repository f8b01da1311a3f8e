"""The evaluation protocol every learner shares: greedy evaluations on fixed seeds off the training clock,
an early stop after ``early_stop`` evaluations in a row at the env's reward threshold, and the final
100-play test of the last and the best model on other fixed seeds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from pipeline.algos.record import TrainingRecord
from pipeline.analysis.evaluation import evaluate, evaluate_env, plays_summary
from pipeline.analysis.video import record_episodes
from pipeline.envs import reward_threshold, time_limit
from pipeline.envs.factory import BACKENDS, TORCH_ENVS, Backend
from pipeline.run.config import RunConfig
from pipeline.run.errors import ConfigError

EVAL_SEED, TEST_SEED = 2_000_000, 1_000_000


@dataclass(frozen=True)
class ProtocolConfig(RunConfig):
    """Fields of the env and of the evaluation protocol."""

    env_id: str = "CartPole-v1"
    """Gymnasium id (CartPole-v0, CartPole-v1, Acrobot-v1, ...)."""
    backend: Backend = "auto"
    """Env backend: auto (torch for CartPole and Pendulum), torch, gym."""
    eval_every: int = 10_000
    """Greedy evaluation every this many frames (0: only at the end)."""
    eval_episodes: int = 20
    """Episodes per evaluation (separate env copies, fixed seeds)."""
    early_stop: int = 3
    """Stop after this many evaluations in a row at the env's reward threshold (0: never)."""
    test_episodes: int = 100
    """The final test: greedy plays of the last and the best model."""
    progress: bool = True
    """Show a progress bar (on a terminal only)."""
    video: int = 0
    """Greedy episodes of the last model rendered to video.gif in the run directory, from the test's first seeds
    (gymnasium's rgb_array frames; 0: none)."""


def validate_protocol(cfg: ProtocolConfig) -> None:
    """Refuse bad protocol fields, an unknown env id or backend, with one :class:`ConfigError`."""
    for name in ("eval_episodes", "test_episodes"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    for name in ("eval_every", "early_stop", "video"):
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name} must be >= 0, got {getattr(cfg, name)}", name)
    time_limit(cfg.env_id)  # unknown ids refused here, before any directory is made
    if cfg.backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {BACKENDS}, got {cfg.backend!r}", "backend")
    if cfg.backend == "torch" and cfg.env_id not in TORCH_ENVS:
        raise ConfigError(
            f"backend torch runs {', '.join(sorted(TORCH_ENVS))} only, got env_id {cfg.env_id!r}; use auto or gym",
            "backend",
            "env_id",
        )


def evaluate_now(eval_env, actor, model: torch.nn.Module, record: TrainingRecord, env_id: str, logger) -> float:
    """One greedy evaluation on the fixed evaluation seeds, recorded (``model``'s weights kept when best) and
    logged at the record's frame count."""
    out = evaluate_env(eval_env, actor, time_limit(env_id), EVAL_SEED, deterministic=True)
    mean = record.add_eval(out["returns"], model)
    logger.log_scalar("eval/mean_return", mean, step=record.frames)
    logger.log_scalar("eval/min_return", out["returns"].min().item(), step=record.frames)
    return mean


def success_level(env_id: str) -> float | None:
    """A "solved play": CartPole reaches its time limit (the coursework report's plays reaching 500);
    elsewhere (Acrobot, where the limit means failure) the return reaches the env's reward threshold
    (``None`` where the env has none, as Pendulum: no solved plays are counted)."""
    return time_limit(env_id) if env_id.startswith("CartPole") else reward_threshold(env_id)


def plays_test(cfg: ProtocolConfig, actor, device) -> dict:
    """The 100-play test: greedy plays on the test seeds, summarised."""
    returns = evaluate(
        cfg.env_id, actor, cfg.test_episodes, TEST_SEED, backend=cfg.backend, deterministic=True, device=device
    )["returns"]
    return plays_summary(returns, success_level(cfg.env_id))


def last_and_best_plays(
    cfg: ProtocolConfig, actor, model: torch.nn.Module, record: TrainingRecord, device, logger
) -> tuple[dict, dict, dict]:
    """Test the last model and the best evaluated one (``model`` is left holding the last weights), logged unless
    ``logger`` is None (a finished run resumed: its test is in TensorBoard already); returns
    ``(test_last, test_best, last_state)``."""
    last_state = {k: v.clone() for k, v in model.state_dict().items()}
    test_last = plays_test(cfg, actor, device)
    model.load_state_dict(record.best_state or last_state)
    test_best = plays_test(cfg, actor, device)
    model.load_state_dict(last_state)
    if logger is not None:
        logger.log_scalar("test/mean_return", test_last["mean"], step=record.frames)
        logger.log_scalar("test/best_model_mean_return", test_best["mean"], step=record.frames)
    return test_last, test_best, last_state


def record_video(cfg: ProtocolConfig, actor, run_dir: Path, device) -> dict:
    """With ``cfg.video``, that many greedy episodes of ``actor`` from the test's first seeds to
    ``run_dir/video.gif``; returns ``{"file", "steps"}`` (empty without)."""
    if not cfg.video:
        return {}
    steps = record_episodes(cfg.env_id, actor, run_dir / "video.gif", cfg.video, TEST_SEED, device)
    return {"file": "video.gif", "steps": steps}
