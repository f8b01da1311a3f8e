"""Run plumbing every recipe shares: the command line, config checks, run directories,
the TensorBoard logger, checkpoints, seeding, device choice and library versions."""

from pipeline.run.errors import ConfigError
from pipeline.run.runtime import library_versions, run_record, seed_everything, select_device

__all__ = ["ConfigError", "library_versions", "run_record", "seed_everything", "select_device"]
