"""The lecture's standard header as functions: seeding, device choice, library versions."""

from __future__ import annotations

import datetime
import importlib.metadata
import platform
import random

import numpy as np
import torch

_LIBRARIES = (
    "torch",
    "torchrl",
    "tensordict",
    "gymnasium",
    "numpy",
    "scipy",
    "statsmodels",
    "tensorboard",
    "matplotlib",
    "tyro",
)


def seed_everything(seed: int) -> None:
    """Seed Python's ``random``, NumPy's global RNG and torch (CPU and every CUDA device).

    Examples:
        >>> seed_everything(0); a = torch.rand(1)
        >>> seed_everything(0); bool(torch.rand(1) == a)
        True
    """
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**63:
        from pipeline.run.errors import ConfigError

        raise ConfigError(f"seed must be an integer in [0, 2**63), got {seed!r}", "seed")
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    if torch.cuda.is_available():
        torch.cuda.manual_seed_all(seed)


def select_device(prefer: str | None = None) -> torch.device:
    """Pick the device: ``prefer`` if given, else CUDA > MPS > CPU.

    Args:
        prefer: ``"cpu"``, ``"cuda"``, ``"cuda:1"``, ``"mps"`` or ``None``/``"auto"``.
    """
    from pipeline.run.errors import ConfigError

    if prefer not in (None, "auto"):
        try:
            device = torch.device(prefer)
        except RuntimeError:
            raise ConfigError(f"device must be auto, cpu, cuda, cuda:N or mps, got {prefer!r}") from None
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ConfigError(f"device {prefer!r} requested but CUDA is not available")
        if device.type == "mps" and not torch.backends.mps.is_available():
            raise ConfigError(f"device {prefer!r} requested but MPS is not available")
        return device
    if torch.cuda.is_available():
        return torch.device("cuda")
    if hasattr(torch.backends, "mps") and torch.backends.mps.is_available():
        return torch.device("mps")
    return torch.device("cpu")


def library_versions() -> dict[str, str]:
    """Installed versions of the libraries a result depends on, plus Python's."""
    versions = {"python": platform.python_version()}
    for name in _LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def run_record(seed: int, device: torch.device | str) -> dict:
    """What every run directory stores besides the config: seed, device, versions, host, date."""
    device = torch.device(device)
    record = {
        "seed": seed,
        "device": str(device),
        "versions": library_versions(),
        "platform": platform.platform(),
        "torch_threads": torch.get_num_threads(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    if device.type == "cuda":
        record["device_name"] = torch.cuda.get_device_name(device)
    return record
