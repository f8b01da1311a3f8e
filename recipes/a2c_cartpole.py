"""A2C on CartPole through TorchRL's pieces: env -> Collector -> GAE -> A2CLoss -> optimiser -> logger.

    python recipes/a2c_cartpole.py                       # CartPole-v1, solves it and prints the 100-play test
    python recipes/a2c_cartpole.py --env-id Acrobot-v1
    python recipes/a2c_cartpole.py --resume runs/a2c_cartpole/<stamp>
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE
from tqdm import tqdm

from pipeline.checkpoint import StopRequest, env_state, load_checkpoint, load_env_state, restore_rng, save_checkpoint
from pipeline.cli import run_cli
from pipeline.envs import make_env, reward_threshold, time_limit
from pipeline.errors import ConfigError
from pipeline.evaluation import evaluate, evaluate_env, plays_summary
from pipeline.modules.actor_critic import ACTIVATIONS, make_actor_critic
from pipeline.recipe import RunConfig, config_dict, start_run
from pipeline.rundir import prepare_run_dir, save_torch, write_json
from pipeline.tb import log_metadata, open_logger
from pipeline.training import TrainingRecord

EVAL_SEED, TEST_SEED = 2_000_000, 1_000_000


@dataclass(frozen=True)
class Config(RunConfig):
    """A2C on a discrete-action gymnasium env (CartPole-v1 by default)."""

    env_id: str = "CartPole-v1"
    """Gymnasium id (CartPole-v0, CartPole-v1, Acrobot-v1, ...)."""
    backend: str = "auto"
    """Env backend: auto (torch for CartPole), torch, gym."""
    num_envs: int = 32
    """Parallel env copies in the collector."""
    steps: int = 5
    """Rollout length per update (frames per batch = num_envs * steps)."""
    frames: int = 500_000
    """Budget in frames (env steps over all copies)."""
    episodes: int | None = None
    """Budget in completed training episodes instead of frames (the seed's unit)."""
    gamma: float = 0.99
    """Discount factor."""
    gae_lambda: float = 1.0
    """GAE lambda; 1.0 is the classic n-step A2C advantage."""
    lr: float = 2e-3
    """Learning rate."""
    lr_schedule: str = "linear"
    """constant, or linear: annealed to 0 at the end of the frame budget."""
    optimizer: str = "rmsprop"
    """adam or rmsprop."""
    optim_eps: float = 1e-5
    """Epsilon of Adam / RMSprop."""
    max_grad_norm: float = 0.5
    """Gradient clipping by global norm."""
    entropy_coef: float = 0.0
    """Entropy bonus coefficient (0, as rl-baselines3-zoo's CartPole A2C)."""
    critic_coef: float = 0.5
    """Critic loss coefficient."""
    critic_loss: str = "l2"
    """Critic loss: l2, l1 or smooth_l1."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of actor and critic."""
    activation: str = "tanh"
    """tanh, relu or elu."""
    shared: bool = False
    """One trunk for actor and critic."""
    eval_every: int = 10_000
    """Greedy evaluation every this many frames (0: only at the end)."""
    eval_episodes: int = 20
    """Episodes per evaluation (separate env copies, fixed seeds)."""
    early_stop: int = 3
    """Stop after this many evaluations in a row at the env's reward threshold (0: never)."""
    test_episodes: int = 100
    """The final test: plays of the kept models."""
    checkpoint_every: int = 500
    """Checkpoint every this many updates (and at the end; 0: end only)."""
    resume: Path | None = None
    """Continue the run in this directory from its checkpoint (other fields are read from it)."""
    progress: bool = True
    """Show a progress bar."""


def validate(cfg: Config) -> None:
    positive = {"num_envs": cfg.num_envs, "steps": cfg.steps, "frames": cfg.frames,
                "eval_episodes": cfg.eval_episodes, "test_episodes": cfg.test_episodes}
    for name, value in positive.items():
        if value < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    for name, value in (("eval_every", cfg.eval_every), ("early_stop", cfg.early_stop),
                        ("checkpoint_every", cfg.checkpoint_every)):
        if value < 0:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 0, got {value}")
    if cfg.max_grad_norm <= 0 or cfg.optim_eps <= 0:
        raise ConfigError(f"--max-grad-norm and --optim-eps must be > 0, got {cfg.max_grad_norm}, {cfg.optim_eps}")
    if cfg.episodes is not None and cfg.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {cfg.episodes}")
    if not 0 < cfg.lr < 1:
        raise ConfigError(f"--lr must be in (0, 1), got {cfg.lr}")
    if not 0 <= cfg.gamma <= 1 or not 0 <= cfg.gae_lambda <= 1:
        raise ConfigError(f"--gamma and --gae-lambda must be in [0, 1], got {cfg.gamma}, {cfg.gae_lambda}")
    for name, value, allowed in (("optimizer", cfg.optimizer, ("adam", "rmsprop")),
                                 ("critic-loss", cfg.critic_loss, ("l2", "l1", "smooth_l1")),
                                 ("lr-schedule", cfg.lr_schedule, ("constant", "linear")),
                                 ("activation", cfg.activation, tuple(ACTIVATIONS))):
        if value not in allowed:
            raise ConfigError(f"--{name} must be one of {allowed}, got {value!r}")
    if not cfg.hidden or min(cfg.hidden) < 1:
        raise ConfigError(f"--hidden must be positive widths, got {list(cfg.hidden)}")
    time_limit(cfg.env_id)  # unknown ids refused here, before any directory is made


def resumed_config(run_dir: Path) -> Config:
    """The config stored in a run directory, for ``--resume``."""
    path = Path(run_dir) / "config.json"
    if not path.exists():
        raise ConfigError(f"--resume {str(run_dir)!r} has no config.json")
    stored = json.loads(path.read_text())["config"]
    fields = {f.name for f in dataclasses.fields(Config)}
    stored = {k: v for k, v in stored.items() if k in fields}
    stored["hidden"] = tuple(stored["hidden"])
    stored["out"], stored["resume"] = Path(run_dir), Path(run_dir)
    return Config(**stored)


def main(cfg: Config) -> dict:
    resuming = cfg.resume is not None
    if resuming:
        cfg = resumed_config(cfg.resume)
    validate(cfg)
    threshold = reward_threshold(cfg.env_id)
    limit = time_limit(cfg.env_id)
    # a "solved play": CartPole reaches its time limit (the seed's plays reaching 500); elsewhere
    # (Acrobot, where the limit means failure) the return reaches the env's reward threshold
    success_at = limit if cfg.env_id.startswith("CartPole") else threshold
    run = start_run(dataclasses.replace(cfg, overwrite=cfg.overwrite or resuming), "a2c_cartpole")
    if run.device.type == "cpu":
        torch.set_num_threads(1)

    # Create env
    env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=cfg.seed, device=run.device, backend=cfg.backend)
    eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=run.device, backend=cfg.backend)

    # Create models
    actor, critic = make_actor_critic(env, cfg.hidden, cfg.activation, cfg.shared, device=run.device)

    # Create advantage and loss
    advantage = GAE(gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic, average_gae=False)
    loss_module = A2CLoss(actor, critic, entropy_coeff=cfg.entropy_coef, critic_coeff=cfg.critic_coef,
                          loss_critic_type=cfg.critic_loss)

    # Create optimiser
    params = list(loss_module.parameters())
    if cfg.optimizer == "adam":
        optim = torch.optim.Adam(params, lr=cfg.lr, eps=cfg.optim_eps)
    else:
        optim = torch.optim.RMSprop(params, lr=cfg.lr, eps=cfg.optim_eps, alpha=0.99)

    # Create logger
    logger = open_logger(run.dir)
    if not resuming:
        log_metadata(logger, run.record, config_dict(cfg))

    # Create collector
    collector = Collector(env, actor, frames_per_batch=cfg.num_envs * cfg.steps, total_frames=-1,
                          device=run.device, auto_register_policy_transforms=False)
    record = TrainingRecord(threshold=threshold, early_stop=cfg.early_stop)
    if resuming:
        ckpt = load_checkpoint(run.dir)
        loss_module.load_state_dict(ckpt["loss_module"])
        optim.load_state_dict(ckpt["optimizer"])
        collector.load_state_dict(ckpt["collector"])
        collector._carrier.update(ckpt["carrier"])
        load_env_state(env, ckpt["env"])
        record = TrainingRecord.from_state(ckpt["record"])
        restore_rng(ckpt)

    def checkpoint():
        save_checkpoint(run.dir, {
            "loss_module": loss_module.state_dict(), "optimizer": optim.state_dict(),
            "collector": collector.state_dict(), "carrier": collector._carrier.clone(),
            "env": env_state(env), "record": record.state(),
        })

    def evaluate_now():
        out = evaluate_env(eval_env, actor, limit, EVAL_SEED, deterministic=True)
        mean = record.add_eval(out["returns"], loss_module)
        logger.log_scalar("eval/mean_return", mean, step=record.frames)
        logger.log_scalar("eval/min_return", out["returns"].min().item(), step=record.frames)

    budget = f"{cfg.episodes} episodes" if cfg.episodes else f"{cfg.frames:,} frames"
    bar = tqdm(total=cfg.episodes or cfg.frames, initial=record.episodes if cfg.episodes else record.frames,
               unit="ep" if cfg.episodes else "frames", file=sys.stderr, dynamic_ncols=True,
               mininterval=0.5, disable=not cfg.progress or not sys.stderr.isatty())
    def out_of_budget() -> bool:
        return record.episodes >= cfg.episodes if cfg.episodes else record.frames >= cfg.frames

    with StopRequest() as stop:
        tick = time.perf_counter()
        # a resumed run that had already ended goes straight to the end
        for data in (collector if not (out_of_budget() or record.should_stop()) else ()):
            # Advantage, loss, update
            with torch.no_grad():
                advantage(data)
            losses = loss_module(data)
            total = sum(v for k, v in losses.items() if k.startswith("loss_"))
            if cfg.lr_schedule == "linear":
                for group in optim.param_groups:
                    group["lr"] = cfg.lr * max(0.0, 1.0 - record.frames / cfg.frames)
            optim.zero_grad(set_to_none=True)
            total.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            optim.step()

            # Bookkeeping and logging
            now = time.perf_counter()
            record.train_seconds += now - tick
            done = data["next", "done"].squeeze(-1)
            finished = data["next", "episode_reward"].squeeze(-1)[done]
            metrics = record.add_update(data.numel(), finished, losses, total, data["advantage"], grad_norm)
            for name, value in metrics.items():
                logger.log_scalar(name, value, step=record.frames)
            logger.log_scalar("train/lr", optim.param_groups[0]["lr"], step=record.frames)
            bar.update(len(finished) if cfg.episodes else data.numel())
            bar.set_postfix(ret=f"{record.recent_mean():.0f}", fps=f"{record.frames / max(record.train_seconds, 1e-9):,.0f}")

            # Evaluate (off the clock), checkpoint, stop
            if cfg.eval_every and record.frames >= record.next_eval(cfg.eval_every):
                evaluate_now()
            if record.should_stop() or out_of_budget() or stop.requested:
                break
            if cfg.checkpoint_every and record.updates % cfg.checkpoint_every == 0:
                checkpoint()
            tick = time.perf_counter()
        bar.close()
        if stop.requested:
            checkpoint()
            collector.shutdown()
            logger.experiment.close()
            name = "SIGINT" if stop.signum == 2 else "SIGTERM"
            print(f"{name}: stopped after {record.frames:,} frames; checkpoint saved. Resume with:\n"
                  f"  python recipes/a2c_cartpole.py --resume {run.dir}")
            raise SystemExit(130 if stop.signum == 2 else 143)

    # The end: last evaluation, checkpoint, the 100-play test of the last and the best model
    if not record.evals or record.evals[-1]["frames"] != record.frames:
        evaluate_now()
    checkpoint()
    collector.shutdown()
    save_torch(run.dir / "last_model.pt", loss_module.state_dict())
    save_torch(run.dir / "best_model.pt", record.best_state or loss_module.state_dict())
    test_last = plays_summary(evaluate(cfg.env_id, actor, cfg.test_episodes, TEST_SEED, backend=cfg.backend,
                                       deterministic=True, device=run.device)["returns"], success_at)
    loss_module.load_state_dict(record.best_state or loss_module.state_dict())
    test_best = plays_summary(evaluate(cfg.env_id, actor, cfg.test_episodes, TEST_SEED, backend=cfg.backend,
                                       deterministic=True, device=run.device)["returns"], success_at)
    for name, value in (("test/mean_return", test_last["mean"]), ("test/best_model_mean_return", test_best["mean"])):
        logger.log_scalar(name, value, step=record.frames)
    logger.experiment.close()
    env.close(raise_if_closed=False), eval_env.close(raise_if_closed=False)

    summary = {"env_id": cfg.env_id, "reward_threshold": threshold, "budget": budget,
               **record.summary(), "test": test_last, "test_best": test_best}
    write_json(run.dir / "summary.json", summary)
    print_report(cfg, summary, run.dir)
    return summary


def read_summary(run_dir: Path) -> dict:
    """``summary.json`` of a finished run."""
    return json.loads((Path(run_dir) / "summary.json").read_text())


def load_actor(run_dir: Path, which: str = "last", env_id: str | None = None):
    """The trained actor of a run directory (``which``: ``"last"`` or ``"best"``), for ``env_id``'s specs."""
    cfg = resumed_config(run_dir)
    path = Path(run_dir) / f"{which}_model.pt"
    if not path.exists():
        raise ConfigError(f"{str(run_dir)!r} has no {path.name}; is it a finished a2c_cartpole run?")
    env = make_env(env_id or cfg.env_id)
    actor, critic = make_actor_critic(env, cfg.hidden, cfg.activation, cfg.shared)
    loss_module = A2CLoss(actor, critic)
    loss_module.load_state_dict(torch.load(path, weights_only=False))
    env.close()
    return actor, cfg


def print_report(cfg: Config, s: dict, run_dir: Path) -> None:
    solve = (f"first reached {s['reward_threshold']:.0f} after {s['frames_to_solve']:,} frames "
             f"({s['seconds_to_solve']:.1f} s)" if s["frames_to_solve"] is not None else "never reached the threshold")
    print(f"{cfg.env_id}: {s['frames']:,} frames in {s['train_seconds']:.1f} s of training "
          f"({s['frames'] / max(s['train_seconds'], 1e-9):,.0f} frames/s); evaluation {solve}")
    print(f"{'model':<6} {'plays':>5} {'mean':>8} {'std':>7} {'min':>6} {'max':>6} {'var':>9} {'95% CI':>17} {'solved':>6}")
    for name, t in (("last", s["test"]), ("best", s["test_best"])):
        print(f"{name:<6} {t['episodes']:>5} {t['mean']:>8.1f} {t['std']:>7.1f} {t['min']:>6.0f} {t['max']:>6.0f} "
              f"{t['var']:>9.1f} [{t['ci_low']:>7.1f}, {t['ci_high']:>7.1f}] {t['solved_plays']:>6}")
    print(f"run directory: {run_dir}")


if __name__ == "__main__":
    run_cli(Config, main)
