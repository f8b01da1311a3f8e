"""The pieces of REINFORCE with a linear softmax policy (the lecture's bonus homework) that its recipe chains:
the config and its checks, the optimiser, the advantage, the summary over seeds, plots and the report.

The chain (env -> Collector of complete episodes -> reward-to-go -> ReinforceLoss -> Adam -> logger) and its
loop are written out in ``recipes/reinforce_linear.py``. One update uses ``batch_episodes`` complete episodes:
the Collector's ``trajs_per_batch`` assembles them from the env copies (no frame is thrown away),
:func:`torchrl.objectives.value.functional.reward2go` gives each step its discounted return ``G_t``, and
TorchRL's ``ReinforceLoss`` takes ``-log pi(a_t|s_t) * A_t`` with ``A_t = G_t`` (no baseline) or
``G_t - V(s_t)`` (a learned state-value baseline, fitted to ``G_t`` by the same loss's value term). With
``normalize_advantage`` (the default) the batch's advantages are standardised, which subtracts their batch
mean: the "without" variant then has a constant per-batch baseline, and "with" a learned state-dependent one.
An episode still running when an update happens finishes under the updated policy (the Collector keeps it,
possibly across several updates), and no importance weight corrects for that: the batches are nearly, not
exactly, on-policy.

    >>> run_name(True, 3)
    'runs/with_baseline_seed3'
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import matplotlib.pyplot as plt
import torch
from torchrl.objectives.value.functional import reward2go

from pipeline.algos.protocol import ProtocolConfig, validate_protocol
from pipeline.algos.record import TrainingRecord
from pipeline.algos.session import Budget
from pipeline.analysis.stats import iqm
from pipeline.envs import require_discrete, reward_threshold
from pipeline.run.errors import ConfigError
from pipeline.run.parallel import StudyConfig
from pipeline.run.rundir import save_figure

RECIPE = "reinforce_linear"
Baseline = Literal["without", "with", "both"]
VARIANTS = {"without": (False,), "with": (True,), "both": (False, True)}  # the runs of each Baseline


@dataclass(frozen=True)
class Config(ProtocolConfig, StudyConfig):
    """REINFORCE with a linear softmax policy on a discrete-action gymnasium env."""

    baseline: Baseline = "both"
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
            raise ConfigError(f"{name} must be >= 1, got {getattr(cfg, name)}", name)
    if cfg.episodes is not None and cfg.episodes < 1:
        raise ConfigError(f"episodes must be >= 1, got {cfg.episodes}", "episodes")
    if cfg.baseline not in VARIANTS:
        raise ConfigError(f"baseline must be one of {tuple(VARIANTS)}, got {cfg.baseline!r}", "baseline")
    for name in ("lr", "critic_lr"):
        if not 0 < getattr(cfg, name) < 1:
            raise ConfigError(f"{name} must be in (0, 1), got {getattr(cfg, name)}", name)
    if not 0 <= cfg.gamma <= 1:
        raise ConfigError(f"gamma must be in [0, 1], got {cfg.gamma}", "gamma")
    if not 0 <= cfg.max_grad_norm < float("inf"):
        raise ConfigError(f"max_grad_norm must be finite and >= 0, got {cfg.max_grad_norm}", "max_grad_norm")
    if any(h < 1 for h in cfg.critic_hidden):  # the network's own check names its "hidden"; here the field's name
        raise ConfigError(f"critic_hidden must be positive widths, got {list(cfg.critic_hidden)}", "critic_hidden")
    require_discrete(cfg.env_id, "reinforce_linear's softmax policy")


def make_optimizer(cfg: Config, actor, critic, baseline: bool) -> torch.optim.Adam:
    """Adam over the linear policy (``lr``) and, with a baseline, the critic (``critic_lr``)."""
    groups = [{"params": list(actor.parameters()), "lr": cfg.lr}]
    if baseline:
        groups.append({"params": list(critic.parameters()), "lr": cfg.critic_lr})
    return torch.optim.Adam(groups)


def advantages(data, critic, cfg: Config, baseline: bool) -> torch.Tensor:
    """Each step's return-to-go ``G_t`` (written as ``value_target``) minus, with a baseline, ``V(s_t)``;
    standardised over the batch with ``normalize_advantage``."""
    returns = reward2go(data["next", "reward"], data["next", "done"], cfg.gamma, time_dim=-2)
    data["value_target"] = returns
    advantage = returns
    if baseline:
        with torch.no_grad():
            advantage = returns - critic(data.select(*critic.in_keys))["state_value"]
    if cfg.normalize_advantage and advantage.numel() > 1:
        advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
    return advantage


def budget(cfg: Config) -> Budget:
    """When one run ends: ``episodes`` with an episode budget, else ``frames``."""
    return Budget(frames=cfg.frames, episodes=cfg.episodes)


def run_summary(seed: int, baseline: bool, run_dir: Path, record: TrainingRecord, test_last: dict, test_best: dict):
    """One (variant, seed) run's ``summary.json``: the record's figures, its episode returns and the two tests."""
    return {
        "seed": seed,
        "baseline": baseline,
        "run_dir": str(run_dir),
        **record.summary(),
        "episode_returns": record.episode_returns,
        "test": test_last,
        "test_best": test_best,
    }


def run_name(baseline: bool, seed: int) -> str:
    """The directory of one (variant, seed) run under the recipe's run directory."""
    return f"runs/{'with' if baseline else 'without'}_baseline_seed{seed}"


def aggregate(cfg: Config, runs: list[dict]) -> dict:
    """The recipe's summary: per variant the test means over seeds, their IQM and the solved seeds."""
    variants = {}
    for baseline in VARIANTS[cfg.baseline]:
        rs = [r for r in runs if r["baseline"] == baseline]
        tests = torch.tensor([r["test"]["mean"] for r in rs])
        variants["with" if baseline else "without"] = {
            "seeds": len(rs),
            "test_means": tests.tolist(),
            "test_iqm": iqm(tests),
            "test_mean": tests.mean().item(),
            "median_train_seconds": torch.tensor([r["train_seconds"] for r in rs]).median().item(),
            "solved_seeds": sum(r["test"]["mean"] >= (reward_threshold(cfg.env_id) or float("inf")) for r in rs),
        }
    return {
        "env_id": cfg.env_id,
        "reward_threshold": reward_threshold(cfg.env_id),
        "variants": variants,
        "runs": [{k: v for k, v in r.items() if k != "episode_returns"} for r in runs],
    }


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
    ax.set(
        xlabel="training episode",
        ylabel="return (20-episode running mean)",
        title="REINFORCE, linear softmax policy: mean and min-max over seeds",
    )
    ax.legend()
    save_figure(fig, path)


def plot_evaluations(runs: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in runs:
        ax.plot(
            [e["frames"] for e in r["evaluations"]],
            [e["mean"] for e in r["evaluations"]],
            "o-",
            ms=3,
            color="C1" if r["baseline"] else "C0",
            alpha=0.7,
            label=f"{'with' if r['baseline'] else 'without'} baseline",
        )
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=False))
    ax.legend(unique.values(), unique.keys())
    ax.set(xlabel="frames", ylabel="greedy evaluation return (20 episodes)", title="REINFORCE evaluations per seed")
    save_figure(fig, path)


def report(s: dict, run_dir: Path) -> str:
    """The 100-play test table (last and best model of every run) and the over-seeds line per variant."""
    lines = [
        f"{'baseline':<8} {'seed':>5} {'model':<5} {'frames':>9} {'train s':>7} {'mean':>7} {'std':>6} "
        f"{'min':>5} {'max':>5} {'95% CI':>16} {'solved':>6}"
    ]
    for r in s["runs"]:
        for name in ("last", "best"):
            t = r["test" if name == "last" else "test_best"]
            lines.append(
                f"{'with' if r['baseline'] else 'without':<8} {r['seed']:>5} {name:<5} {r['frames']:>9,} "
                f"{r['train_seconds']:>7.1f} {t['mean']:>7.1f} {t['std']:>6.1f} {t['min']:>5.0f} "
                f"{t['max']:>5.0f} [{t['ci_low']:>6.1f}, {t['ci_high']:>6.1f}] {str(t['solved_plays']):>6}"
            )
    for name, v in s["variants"].items():
        lines.append(
            f"{name} baseline: last-model test mean {v['test_mean']:.1f} (IQM {v['test_iqm']:.1f}) over "
            f"{v['seeds']} seeds; {v['solved_seeds']}/{v['seeds']} at the threshold "
            f"{s['reward_threshold']}; median {v['median_train_seconds']:.1f} s of training"
        )
    lines.append(f"run directory: {run_dir}")
    return "\n".join(lines)
