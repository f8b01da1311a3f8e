"""pipeline: classic RL experiments as a TorchRL modular pipeline.

Layers, bottom to top: ``run`` (plumbing), ``envs``, ``modules``, ``losses``, ``tabular``,
``analysis``, ``algos`` (one ``train(cfg)`` per algorithm). See ``docs/design.md``.
"""

from pipeline.envs.maze.gymnasium_env import register_envs
from pipeline.run.errors import ConfigError
from pipeline.run.runtime import library_versions, run_record, seed_everything, select_device

register_envs()

__all__ = ["ConfigError", "library_versions", "run_record", "seed_everything", "select_device"]
