"""pipeline: classic RL experiments as a TorchRL modular pipeline."""

from pipeline.errors import ConfigError
from pipeline.runtime import library_versions, run_record, seed_everything, select_device

__all__ = ["ConfigError", "library_versions", "run_record", "seed_everything", "select_device"]
