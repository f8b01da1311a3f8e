"""REINFORCE with a linear softmax policy (the lecture's bonus homework), through TorchRL's pieces:
env -> Collector (complete episodes) -> reward-to-go -> ReinforceLoss -> Adam -> logger.

    >>> from pipeline.algos import reinforce
    >>> result = reinforce.train(reinforce.Config(seeds=1, baseline="with"))        # doctest: +SKIP
    >>> result.summary["runs"][0]["test"]["mean"], result.actors                     # doctest: +SKIP

One update uses ``batch_episodes`` complete episodes: the Collector's ``trajs_per_batch`` assembles
them from the env copies (no frame is thrown away), :func:`torchrl.objectives.value.functional.reward2go`
gives each step its discounted return ``G_t``, and TorchRL's ``ReinforceLoss`` takes
``-log pi(a_t|s_t) * A_t`` with ``A_t = G_t`` (no baseline) or ``G_t - V(s_t)`` (a learned state-value
baseline, fitted to ``G_t`` by the same loss's value term). With ``normalize_advantage`` (the default) the
batch's advantages are standardised, which subtracts their batch mean: the "without" variant then has a
constant per-batch baseline, and "with" a learned state-dependent one. An episode still running when an update
happens finishes under the updated policy (the Collector keeps it, possibly across several updates), and no
importance weight corrects for that: the batches are nearly, not exactly, on-policy. :func:`build` and
:func:`update` compose by hand as in :mod:`pipeline.algos.a2c`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import torch
from torchrl.collectors import Collector
from torchrl.objectives import ReinforceLoss
from torchrl.objectives.value.functional import reward2go

from pipeline.algos import protocol
from pipeline.algos.protocol import ProtocolConfig, last_and_best_plays, validate_protocol
from pipeline.algos.record import TrainingRecord
from pipeline.analysis.stats import iqm
from pipeline.envs import make_env, require_discrete, reward_threshold
from pipeline.modules.actor_critic import make_critic, make_linear_actor
from pipeline.run.config import config_dict, start_run
from pipeline.run.errors import ConfigError
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.progress import progress
from pipeline.run.rundir import release_lock, save_figure, save_torch, write_json

RECIPE = "reinforce_linear"
VARIANTS = {"without": (False,), "with": (True,), "both": (False, True)}


@dataclass(frozen=True)
class Config(ProtocolConfig):
    """REINFORCE with a linear softmax policy on a discrete-action gymnasium env."""

    baseline: str = "both"
    """with (a learned state-value baseline), without, or both (each trained on every seed)."""
    seeds: int = 3
    """Training seeds per variant: seed, seed + 1, ..."""
    frames: int = 1_000_000
    """Budget per training run in frames (env steps)."""
    episodes: int | None = None
    """Budget per training run in completed episodes instead of frames."""
    batch_episodes: int = 16
    """Complete episodes per update (also the number of env copies)."""
    gamma: float = 0.99
    """Discount factor of the returns G_t."""
    lr: float = 0.02
    """Adam learning rate of the linear policy."""
    critic_lr: float = 0.01
    """Adam learning rate of the baseline."""
    critic_hidden: tuple[int, ...] = (64,)
    """Hidden widths of the baseline V(s) (empty: linear)."""
    normalize_advantage: bool = True
    """Standardise the batch's advantages (mean 0, std 1; the mean subtracted acts as a constant baseline)."""
    max_grad_norm: float = 0.0
    """Clip the gradient's global norm (0: no clipping)."""


def validate(cfg: Config) -> None:
    """Refuse a bad config with a :class:`ConfigError` naming the value and the rule."""
    validate_protocol(cfg)
    for name in ("seeds", "frames", "batch_episodes"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(cfg, name)}")
    if cfg.episodes is not None and cfg.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {cfg.episodes}")
    if cfg.baseline not in VARIANTS:
        raise ConfigError(f"--baseline must be one of {tuple(VARIANTS)}, got {cfg.baseline!r}")
    for name in ("lr", "critic_lr"):
        if not 0 < getattr(cfg, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be in (0, 1), got {getattr(cfg, name)}")
    if not 0 <= cfg.gamma <= 1:
        raise ConfigError(f"--gamma must be in [0, 1], got {cfg.gamma}")
    if not 0 <= cfg.max_grad_norm < float("inf"):
        raise ConfigError(f"--max-grad-norm must be finite and >= 0, got {cfg.max_grad_norm}")
    if any(h < 1 for h in cfg.critic_hidden):
        raise ConfigError(f"--critic-hidden must be positive widths, got {list(cfg.critic_hidden)}")
    require_discrete(cfg.env_id, "reinforce_linear's softmax policy")


@dataclass
class Parts:
    """Everything one REINFORCE run is built from."""

    env: object
    eval_env: object
    actor: object
    critic: object
    loss_module: ReinforceLoss
    optim: torch.optim.Optimizer
    collector: Collector
    record: TrainingRecord
    baseline: bool


def build(cfg: Config, seed: int, baseline: bool, device: torch.device) -> Parts:
    """Env copies, the linear policy, the baseline, ReinforceLoss, Adam and an episode Collector."""
    # Create env (one copy per episode of a batch) and the evaluation env
    env = make_env(cfg.env_id, num_envs=cfg.batch_episodes, seed=seed, device=device, backend=cfg.backend)
    eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=device, backend=cfg.backend)
    # Create models: ReinforceLoss always takes a critic; without a baseline it is neither used nor trained
    actor = make_linear_actor(env, device=device)
    critic = make_critic(env, cfg.critic_hidden, device=device)
    loss_module = ReinforceLoss(actor, critic, loss_critic_type="l2")
    groups = [{"params": list(actor.parameters()), "lr": cfg.lr}]
    if baseline:
        groups.append({"params": list(critic.parameters()), "lr": cfg.critic_lr})
    optim = torch.optim.Adam(groups)
    # Create collector: batches of complete episodes, polled 10 steps per copy at a time
    collector = Collector(env, actor, frames_per_batch=cfg.batch_episodes * 10, total_frames=-1,
                          trajs_per_batch=cfg.batch_episodes, traj_format="cat", device=device,
                          auto_register_policy_transforms=False)
    record = TrainingRecord(threshold=reward_threshold(cfg.env_id), early_stop=cfg.early_stop)
    return Parts(env, eval_env, actor, critic, loss_module, optim, collector, record, baseline)


def update(parts: Parts, data, cfg: Config) -> dict:
    """One REINFORCE step on a batch of complete episodes (flat, ``("next", "done")`` ends each)."""
    done = data["next", "done"]
    returns = reward2go(data["next", "reward"], done, cfg.gamma, time_dim=-2)
    data["value_target"] = returns
    advantage = returns
    if parts.baseline:
        with torch.no_grad():
            advantage = returns - parts.critic(data.select(*parts.critic.in_keys))["state_value"]
    if cfg.normalize_advantage and advantage.numel() > 1:
        advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
    data["advantage"] = advantage
    losses = parts.loss_module(data)
    total = losses["loss_actor"] + (losses["loss_value"] if parts.baseline else 0.0)
    parts.optim.zero_grad(set_to_none=True)
    total.backward()
    params = [p for g in parts.optim.param_groups for p in g["params"]]
    grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm or float("inf"))
    parts.optim.step()
    finished = data["next", "episode_reward"][done.squeeze(-1)].squeeze(-1)
    critic_loss = losses["loss_value"] if parts.baseline else torch.zeros(())
    metrics = parts.record.add_update(data.numel(), finished, {"loss_objective": losses["loss_actor"],
                                                               "loss_critic": critic_loss}, total, advantage, grad_norm)
    metrics["_finished"] = len(finished)
    return metrics


def evaluate_now(parts: Parts, cfg: Config, logger) -> float:
    """Greedy evaluation on the fixed evaluation seeds (off the training clock)."""
    return protocol.evaluate_now(parts.eval_env, parts.actor, parts.loss_module, parts.record, cfg.env_id, logger)


def _out_of_budget(cfg: Config, record: TrainingRecord) -> bool:
    return record.episodes >= cfg.episodes if cfg.episodes else record.frames >= cfg.frames


def train_one(cfg: Config, seed: int, baseline: bool, run_dir: Path, device: torch.device) -> dict:
    """Train one policy (seed, variant) into ``run_dir`` (TensorBoard, models); returns its summary and actor."""
    torch.manual_seed(seed)
    parts = build(cfg, seed, baseline, device)
    record = parts.record
    logger = open_logger(run_dir)
    name = f"{'with' if baseline else 'without'} baseline, seed {seed}"
    bar = progress(total=cfg.episodes or cfg.frames, desc=name, unit="ep" if cfg.episodes else "frames",
                   enabled=cfg.progress)
    tick = time.perf_counter()
    for data in parts.collector:
        metrics = update(parts, data, cfg)
        record.train_seconds += time.perf_counter() - tick
        bar.update(metrics.pop("_finished") if cfg.episodes else data.numel())
        for key, value in metrics.items():
            logger.log_scalar(key, value, step=record.frames)
        if cfg.eval_every and record.frames >= record.next_eval(cfg.eval_every):
            evaluate_now(parts, cfg, logger)
        if record.should_stop() or _out_of_budget(cfg, record):
            break
        tick = time.perf_counter()
    bar.close()
    parts.collector.shutdown()
    if not record.evals or record.evals[-1]["frames"] != record.frames:
        evaluate_now(parts, cfg, logger)
    # The 100-play test of the last and the best model
    test_last, test_best, last_state = last_and_best_plays(cfg, parts.actor, parts.loss_module, record, device, logger)
    save_torch(run_dir / "last_model.pt", last_state)
    save_torch(run_dir / "best_model.pt", record.best_state or last_state)
    logger.experiment.close()
    parts.env.close(raise_if_closed=False), parts.eval_env.close(raise_if_closed=False)
    summary = {"seed": seed, "baseline": baseline, "run_dir": str(run_dir), **record.summary(),
               "episode_returns": record.episode_returns, "test": test_last, "test_best": test_best}
    write_json(run_dir / "summary.json", summary)
    return {"summary": summary, "actor": parts.actor}


@dataclass
class Result:
    """What :func:`train` returns: the summary (also in ``summary.json``), the trained actors by
    ``(variant, seed)`` and the run directory."""

    summary: dict
    actors: dict
    run_dir: Path


def train(cfg: Config) -> Result:
    """Every variant on every seed; the over-seeds table, the per-episode return bands, the run directory."""
    validate(cfg)
    run = start_run(cfg, RECIPE)
    if run.device.type == "cpu":
        torch.set_num_threads(1)
    top = open_logger(run.dir)
    log_metadata(top, run.record, config_dict(cfg))
    top.experiment.close()
    runs, actors = [], {}
    jobs = [(b, cfg.seed + k) for b in VARIANTS[cfg.baseline] for k in range(cfg.seeds)]
    for baseline, seed in jobs:
        variant = "with" if baseline else "without"
        out = train_one(cfg, seed, baseline, run.dir / "runs" / f"{variant}_baseline_seed{seed}", run.device)
        runs.append(out["summary"])
        actors[(variant, seed)] = out["actor"]
    variants = {}
    for baseline in VARIANTS[cfg.baseline]:
        rs = [r for r in runs if r["baseline"] == baseline]
        tests = torch.tensor([r["test"]["mean"] for r in rs])
        variants["with" if baseline else "without"] = {
            "seeds": len(rs), "test_means": tests.tolist(), "test_iqm": iqm(tests), "test_mean": tests.mean().item(),
            "median_train_seconds": torch.tensor([r["train_seconds"] for r in rs]).median().item(),
            "solved_seeds": sum(r["test"]["mean"] >= (reward_threshold(cfg.env_id) or float("inf")) for r in rs)}
    summary = {"env_id": cfg.env_id, "reward_threshold": reward_threshold(cfg.env_id), "variants": variants,
               "runs": [{k: v for k, v in r.items() if k != "episode_returns"} for r in runs]}
    plot_returns(runs, run.dir / "episode_returns.png")
    plot_evaluations(runs, run.dir / "evaluations.png")
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    return Result(summary, actors, run.dir)


def _smooth(x: torch.Tensor, window: int = 20) -> torch.Tensor:
    kernel = torch.ones(1, 1, window, dtype=x.dtype) / window
    padded = torch.nn.functional.pad(x.view(1, 1, -1), (window - 1, 0), mode="replicate")
    return torch.nn.functional.conv1d(padded, kernel).flatten()


def plot_returns(runs: list[dict], path: Path) -> None:
    """Training return per episode (a 20-episode running mean), mean over seeds with a min-max band."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for baseline in (False, True):
        rs = [r for r in runs if r["baseline"] == baseline]
        if not rs:
            continue
        n = min(len(r["episode_returns"]) for r in rs)
        y = torch.stack([_smooth(torch.tensor(r["episode_returns"][:n], dtype=torch.float64)) for r in rs])
        x = torch.arange(1, n + 1)
        label = f"{'with' if baseline else 'without'} baseline ({len(rs)} seeds)"
        ax.plot(x, y.mean(0), label=label)
        ax.fill_between(x, y.min(0).values, y.max(0).values, alpha=0.25)
    ax.set(xlabel="training episode", ylabel="return (20-episode running mean)",
           title="REINFORCE, linear softmax policy: mean and min-max over seeds")
    ax.legend()
    save_figure(fig, path)


def plot_evaluations(runs: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in runs:
        ax.plot([e["frames"] for e in r["evaluations"]], [e["mean"] for e in r["evaluations"]], "o-", ms=3,
                color="C1" if r["baseline"] else "C0", alpha=0.7,
                label=f"{'with' if r['baseline'] else 'without'} baseline")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys())
    ax.set(xlabel="frames", ylabel="greedy evaluation return (20 episodes)", title="REINFORCE evaluations per seed")
    save_figure(fig, path)


def report(s: dict, run_dir: Path) -> str:
    """The 100-play test table (last and best model of every run) and the over-seeds line per variant."""
    lines = [f"{'baseline':<8} {'seed':>5} {'model':<5} {'frames':>9} {'train s':>7} {'mean':>7} {'std':>6} "
             f"{'min':>5} {'max':>5} {'95% CI':>16} {'solved':>6}"]
    for r in s["runs"]:
        for name in ("last", "best"):
            t = r["test" if name == "last" else "test_best"]
            lines.append(f"{'with' if r['baseline'] else 'without':<8} {r['seed']:>5} {name:<5} {r['frames']:>9,} "
                         f"{r['train_seconds']:>7.1f} {t['mean']:>7.1f} {t['std']:>6.1f} {t['min']:>5.0f} "
                         f"{t['max']:>5.0f} [{t['ci_low']:>6.1f}, {t['ci_high']:>6.1f}] {str(t['solved_plays']):>6}")
    for name, v in s["variants"].items():
        lines.append(f"{name} baseline: last-model test mean {v['test_mean']:.1f} (IQM {v['test_iqm']:.1f}) over "
                     f"{v['seeds']} seeds; {v['solved_seeds']}/{v['seeds']} at the threshold "
                     f"{s['reward_threshold']}; median {v['median_train_seconds']:.1f} s of training")
    lines.append(f"run directory: {run_dir}")
    return "\n".join(lines)
