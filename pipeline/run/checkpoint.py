"""Checkpoints that survive a kill (atomic writes) and signals that end a run cleanly."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

import torch

from pipeline.run.rundir import save_torch

CHECKPOINT = "checkpoint.pt"


def save_checkpoint(run_dir: Path, state: dict[str, Any]) -> Path:
    """Atomically write ``state`` (plus torch's RNG state) to ``<run_dir>/checkpoint.pt``."""
    path = Path(run_dir) / CHECKPOINT
    save_torch(path, {**state, "torch_rng": torch.get_rng_state()})
    return path


def load_checkpoint(run_dir: Path) -> dict[str, Any]:
    """Read ``<run_dir>/checkpoint.pt``; the caller restores torch's RNG with :func:`restore_rng`."""
    path = Path(run_dir) / CHECKPOINT
    if not path.exists():
        from pipeline.run.errors import ConfigError

        raise ConfigError(f"--resume {str(run_dir)!r} has no {CHECKPOINT}")
    return torch.load(path, weights_only=False)


def restore_rng(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch_rng"])


class StopRequest:
    """While active, SIGINT and SIGTERM set :attr:`signum` instead of killing the process.

    The training loop checks :attr:`requested` after each update, saves a checkpoint and
    exits; a second signal falls back to the default behaviour (immediate stop).
    """

    def __init__(self):
        self.signum: int | None = None
        self._previous = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _handler(self, signum, frame):
        if self.signum is not None:
            for sig, prev in self._previous.items():
                signal.signal(sig, prev)
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread (e.g. inside a Ray worker thread)
                pass
        return self

    def __exit__(self, *exc):
        for sig, prev in self._previous.items():
            signal.signal(sig, prev)
        return False


def env_state(env) -> dict | None:
    """The state a resumed run needs of a torch env (``BatchedPhysicsEnv``: CartPole, Pendulum), under any
    transforms; None for gymnasium ones, which cannot be restored mid-episode."""
    base = getattr(env, "base_env", env)
    return base.env_state_dict() if hasattr(base, "env_state_dict") else None


def load_env_state(env, state: dict | None, collector=None) -> None:
    """Restore :func:`env_state`'s output; with ``collector``, also make it start its next batch from that state
    (TorchRL's public ``Collector.reset``, passing the torch env's ``keep_state``), so a resumed run continues its
    episodes exactly where the checkpoint left them."""
    if state is not None:
        getattr(env, "base_env", env).load_env_state_dict(state)
        if collector is not None:
            collector.reset(keep_state=True)
