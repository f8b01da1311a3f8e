"""The maze of the coursework report: Prim's layout (``layout``), its moves, rewards and transition table
(``table``), the batched TorchRL ``MazeEnv`` / ``QMazeEnv`` (``env``), the gymnasium classes (``gymnasium_env``)
and its pictures (``render``).

``from pipeline.envs.maze import QMazeEnv`` reads the TorchRL env's names on first use (PEP 562), so ``import
pipeline`` (which registers the gymnasium classes) does not import TorchRL.
"""

import importlib


def __getattr__(name: str):
    if name.startswith("__"):
        raise AttributeError(name)
    return getattr(importlib.import_module("pipeline.envs.maze.env"), name)
