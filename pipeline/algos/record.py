"""What a training loop remembers: counters, per-update metrics, evaluations, the best model.

Everything in it is plain data, so it goes into a checkpoint and a resumed run ends with
the same summary as an uninterrupted one.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field

import torch

RECENT = 100  # episodes in the "recent" window (reward variance, progress bar)
LAST_VALUE = ("train/episodes", "time/wall", "time/fps", "train/lr")  # logged as their window's last value
# TorchRL's loss modules name their terms per algorithm (A2C and PPO: loss_objective, loss_critic, loss_entropy;
# REINFORCE: loss_actor, loss_value; SAC: loss_actor, loss_qvalue, loss_alpha): the record files each term under
# its role, so every learner logs loss/actor and loss/critic; a term of no listed role keeps its own name
LOSS_ROLES = {
    "loss_objective": "actor",
    "loss_actor": "actor",
    "loss_critic": "critic",
    "loss_value": "critic",
    "loss_qvalue": "critic",
    "loss_entropy": "entropy",
}


def loss_role(key: str) -> str:
    """The record's name of a loss module's output ``key`` (``loss_objective`` -> ``actor``, ``loss_foo`` -> ``foo``).

    >>> loss_role("loss_value"), loss_role("loss_alpha")
    ('critic', 'alpha')
    """
    return LOSS_ROLES.get(key, key.removeprefix("loss_"))


@dataclass
class TrainingRecord:
    """Counters and histories of one training run.

    Args:
        threshold: the env's reward threshold (solving = an evaluation mean at or above it).
        early_stop: stop after this many evaluations in a row at the threshold (0: never).
        loss_terms: loss roles (:func:`loss_role`) recorded at every update, 0.0 where the loss module returned no
            such term (A2C's ``loss_entropy`` at an entropy coefficient of 0), so the run reports each of them.
    """

    threshold: float | None = None
    early_stop: int = 0
    loss_terms: tuple = ()
    frames: int = 0
    updates: int = 0
    episodes: int = 0
    train_seconds: float = 0.0
    episode_returns: list = field(default_factory=list)
    episode_frames: list = field(default_factory=list)
    losses: dict = field(default_factory=dict)  # role (loss_role) -> per-update values; "total": the loss stepped on
    evals: list = field(default_factory=list)
    best_mean: float = float("-inf")
    best_state: dict | None = None
    log_window: dict = field(default_factory=dict)  # metric -> [sum, count, last] since the last logged window

    def add_update(self, frames: int, finished: torch.Tensor, losses, total, advantage, grad_norm) -> dict:
        """Record one update; returns the namespaced metrics to log against frames.

        ``losses``: the loss module's output (any TorchRL loss: its ``loss_*`` terms are filed by
        :func:`loss_role`; pass only the terms that were optimised); ``total``: the loss the step was taken on.
        ``advantage`` None: a learner without one (DQN), no advantage metrics; ``total`` None: a batch with no
        gradient step (DQN's warm-up), its frames and episodes only (no loss, no gradient norm)."""
        self.frames += frames
        self.updates += 1
        self.episodes += finished.numel()
        self.episode_returns.extend(finished.tolist())
        self.episode_frames.extend([self.frames] * finished.numel())
        metrics: dict = {}
        if total is not None:
            values = {role: 0.0 for role in (*self.loss_terms, *self.losses) if role != "total"}
            values.update({loss_role(k): losses[k].item() for k in losses.keys() if k.startswith("loss_")})
            values["total"] = total.item()
            for k, v in values.items():
                self.losses.setdefault(k, []).append(v)
            metrics = {f"loss/{k}": v for k, v in values.items()}
        if advantage is not None:
            metrics["train/advantage_mean"] = advantage.mean().item()
            metrics["train/advantage_std"] = advantage.std().item()
        if total is not None:
            metrics["train/grad_norm"] = float(grad_norm)
        metrics.update(
            {
                "train/episodes": self.episodes,
                "time/wall": self.train_seconds,
                "time/fps": self.frames / max(self.train_seconds, 1e-9),
            }
        )
        if losses is not None and "entropy" in losses.keys():
            metrics["train/entropy"] = losses["entropy"].item()
        if finished.numel():
            metrics["train/episode_return"] = finished.float().mean().item()
            recent = torch.tensor(self.episode_returns[-RECENT:])
            metrics["train/reward_variance"] = recent.var().item() if recent.numel() > 1 else 0.0
        return metrics

    def window_add(self, metrics: dict) -> None:
        """Add one update's metrics to the window that :meth:`window_flush` logs."""
        for name, value in metrics.items():
            entry = self.log_window.setdefault(name, [0.0, 0, 0.0])
            entry[0] += float(value)
            entry[1] += 1
            entry[2] = float(value)

    def window_flush(self) -> dict:
        """The window's metrics (means over its updates of the per-update values; counts, clocks and the rate:
        their last value), and a new window."""
        out = {
            name: last if name in LAST_VALUE else total / count
            for name, (total, count, last) in self.log_window.items()
        }
        self.log_window = {}
        return out

    def recent_mean(self) -> float:
        recent = self.episode_returns[-RECENT:]
        return sum(recent) / len(recent) if recent else 0.0

    def next_eval(self, every: int) -> int:
        last = self.evals[-1]["frames"] if self.evals else 0
        return (last // every + 1) * every

    def add_eval(self, returns: torch.Tensor, model: torch.nn.Module) -> float:
        """Record an evaluation; keeps a copy of ``model``'s weights when it is the best so far."""
        mean = returns.float().mean().item()
        self.evals.append(
            {
                "frames": self.frames,
                "seconds": self.train_seconds,
                "updates": self.updates,
                "mean": mean,
                "min": returns.min().item(),
            }
        )
        if mean >= self.best_mean:
            self.best_mean = mean
            self.best_state = copy.deepcopy(model.state_dict())
        return mean

    def should_stop(self) -> bool:
        k = self.early_stop
        if not k or self.threshold is None or len(self.evals) < k:
            return False
        return all(e["mean"] >= self.threshold for e in self.evals[-k:])

    def solve_points(self) -> dict:
        """First evaluation at the threshold, and the stable solve (every later one at it too)."""
        first = next((e for e in self.evals if self.threshold is not None and e["mean"] >= self.threshold), None)
        stable = None
        for i, e in enumerate(self.evals):
            if self.threshold is not None and all(x["mean"] >= self.threshold for x in self.evals[i:]):
                stable = e
                break
        return {
            "frames_to_solve": first["frames"] if first else None,
            "seconds_to_solve": first["seconds"] if first else None,
            "frames_to_stable_solve": stable["frames"] if stable else None,
            "seconds_to_stable_solve": stable["seconds"] if stable else None,
        }

    def summary(self) -> dict:
        """The coursework report's figure-4 flat metrics plus counters and the evaluation history."""
        returns = torch.tensor(self.episode_returns or [float("nan")])
        mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")  # noqa: E731
        return {
            "frames": self.frames,
            "updates": self.updates,
            "episodes": self.episodes,
            "train_seconds": self.train_seconds,
            "mean_reward": returns.mean().item(),
            "min_reward": returns.min().item(),
            "max_reward": returns.max().item(),
            "reward_variance": returns.var().item() if returns.numel() > 1 else 0.0,
            **{("mean_overall_loss" if k == "total" else f"mean_{k}_loss"): mean(v) for k, v in self.losses.items()},
            "wall_time": self.train_seconds,
            **self.solve_points(),
            "evaluations": self.evals,
        }

    def state(self) -> dict:
        """The record as numbers, strings, lists, dicts and (``best_state``) tensors: what a checkpoint holds, read
        back with ``weights_only=True`` (:func:`pipeline.run.checkpoint.safe_load`). Every value it stores is a
        Python number (``.item()``, ``float()``, ``tolist()``), never a NumPy one."""
        return dataclasses.asdict(self)

    @classmethod
    def from_state(cls, state: dict) -> TrainingRecord:
        return cls(**{**state, "loss_terms": tuple(state.get("loss_terms", ()))})
