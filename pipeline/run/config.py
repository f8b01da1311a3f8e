"""What every recipe shares: the common config fields and the start of a run."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import torch

from pipeline.run.rundir import acquire_lock, prepare_run_dir, write_config
from pipeline.run.runtime import seed_everything, select_device


@dataclass(frozen=True)
class RunConfig:
    """Fields every recipe takes."""

    seed: int = 0
    """Seed of everything: Python, NumPy, torch and the envs."""
    out: Path | None = None
    """Run directory (default runs/<recipe>/<timestamp>)."""
    overwrite: bool = False
    """Allow --out to point at a directory that already holds a run."""
    device: str = "auto"
    """Device: auto (CUDA > MPS > CPU), cpu, cuda, mps."""


@dataclass
class Run:
    """A started run: its directory, device and the record written to ``config.json``."""

    dir: Path
    device: torch.device
    record: dict


def start_run(cfg: RunConfig, recipe: str, device: str | None = None) -> Run:
    """Seed everything, pick the device, create the run directory and write ``config.json``.

    Call it after the config is validated, so bad input leaves no directory behind.
    """
    seed_everything(cfg.seed)
    dev = select_device(device or cfg.device)  # both refuse bad input before any directory is made
    run_dir = prepare_run_dir(cfg.out, recipe, cfg.overwrite)
    acquire_lock(run_dir)
    record = write_config(run_dir, cfg, cfg.seed, dev)
    return Run(run_dir, dev, record)


def config_dict(cfg) -> dict:
    """A recipe config as a plain dict (for hparams and summaries)."""
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(cfg).items()}
