"""Run a recipe as a command: the one way anything else runs a recipe's chain.

A recipe (``recipes/<name>.py``) is where its chain is written out, stage by stage, with its loop. A sweep's
trial, the cross-test, ``compare_algorithms``, the benchmarks and the reproductions run that same file as a
command — as Hydra's multirun runs TorchRL's sota scripts — with the config's every field as a flag, and read
back the ``summary.json`` it writes. Nothing imports a recipe, and no recipe's blocks are copied.

    >>> from pipeline.run.launch import config_argv
    >>> from pipeline.run.config import RunConfig
    >>> config_argv(RunConfig(seed=3))
    ['--seed', '3', '--out', 'None', '--no-overwrite', '--device', 'auto']
"""

from __future__ import annotations

import dataclasses
import json
import os
import shlex
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

from pipeline.run.errors import ConfigError

RECIPES = Path(__file__).resolve().parents[2] / "recipes"


class RecipeFailed(RuntimeError):
    """A recipe command that exited with an error; the message holds its command and last error line."""


def recipe_path(name: str) -> Path:
    """``recipes/<name>.py`` of this checkout (the recipes are scripts beside the package, not in it)."""
    path = RECIPES / f"{name}.py"
    if not path.exists():
        raise ConfigError(f"no recipe {name!r} in {RECIPES} (the recipes run from a checkout of the project)")
    return path


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def config_argv(cfg) -> list[str]:
    """The command-line flags that make a recipe's ``Config`` equal to ``cfg`` (every field, so a recipe's
    flag-dependent defaults cannot change it)."""
    argv: list[str] = []
    for field in dataclasses.fields(cfg):
        value = getattr(cfg, field.name)
        if isinstance(value, bool):
            argv.append(_flag(field.name) if value else "--no-" + field.name.replace("_", "-"))
        elif isinstance(value, (tuple, list)):
            argv += [_flag(field.name), *(str(v) for v in value)]
        else:
            argv += [_flag(field.name), "None" if value is None else str(value)]
    return argv


def recipe_command(name: str, cfg) -> list[str]:
    """``[python, recipes/<name>.py, flags...]`` for ``cfg``."""
    return [sys.executable, str(recipe_path(name)), *config_argv(cfg)]


def shown_command(name: str, argv: Iterable[str]) -> str:
    """The command as a user would type it from the project's root."""
    return shlex.join(["python", f"recipes/{name}.py", *argv])


def run_recipe(name: str, cfg, summary: str = "summary.json", timeout: float | None = None) -> dict:
    """Run ``recipes/<name>.py`` with ``cfg`` (its ``out`` must be set) and return the ``summary`` JSON file it
    wrote (a path relative to ``cfg.out``). The command's output is kept in ``<out>/command.log``; a failure
    raises :class:`RecipeFailed` with its last error line."""
    if cfg.out is None:
        raise ConfigError(f"run_recipe({name!r}) needs cfg.out: the run directory it reads back")
    return run_command(name, config_argv(cfg), Path(cfg.out), summary, timeout)


def run_command(
    name: str, argv: list[str], out: Path, summary: str = "summary.json", timeout: float | None = None
) -> dict:
    """:func:`run_recipe` with the flags given as they are (``argv`` must send the run to ``out``): for a recipe
    whose ``Config`` lives in its own file, such as the sweep's, which no other file imports."""
    cmd = [sys.executable, str(recipe_path(name)), *argv]
    env = dict(os.environ, PYTHONWARNINGS=os.environ.get("PYTHONWARNINGS", "ignore"))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, stdin=subprocess.DEVNULL)
    if out.is_dir():
        (out / "command.log").write_text(f"$ {shlex.join(cmd)}\n{proc.stdout}{proc.stderr}")
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines() or ["(no output)"])[-1]
        raise RecipeFailed(f"{shown_command(name, argv)} exited {proc.returncode}: {last}")
    return json.loads((out / summary).read_text())
