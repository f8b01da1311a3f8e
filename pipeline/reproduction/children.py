"""Child runs of a reproduction that end when it ends, however it is stopped, and that a resume reads back.

:func:`run_child` runs a recipe as ``pipeline.run.launch.run_command`` does, but under a guard
(``python -m pipeline.reproduction.guard``) in a session of its own: on a normal exit, an exception or SIGTERM /
SIGINT this process kills each running child's process group; on SIGKILL of this process the guard, which the
kernel signals when its parent dies (``PR_SET_PDEATHSIG``), kills the group itself. With ``resume``, a child
whose run directory already holds its summary is read, not rerun, and an A2C or maze child stopped midway goes
on with its own ``--resume``.
"""

from __future__ import annotations

import atexit
import json
import os
import shlex
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from pipeline.run.launch import RecipeFailed, config_argv, recipe_path, shown_command

RESUMABLE = ("a2c_cartpole", "qmaze_tabular")  # children whose --resume goes on from where they stopped
_RUNNING: set[subprocess.Popen] = set()
_FINISHED: set[Path] = set()  # run directories a child finished in this process (one config, one training)
_HANDLED = False


def kill_children() -> None:
    """Kill the process group of every child still running (each child leads a session of its own)."""
    for proc in list(_RUNNING):
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        _RUNNING.discard(proc)


def _on_signal(signum, frame) -> None:
    kill_children()
    raise SystemExit(128 + signum)


def install_handlers() -> None:
    """Kill the children at exit and on SIGTERM / SIGINT (once per process, from the main thread)."""
    global _HANDLED
    if _HANDLED:
        return
    atexit.register(kill_children)
    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    _HANDLED = True


def guarded(cmd: list[str]) -> list[str]:
    """``cmd`` run under the guard that ends it when this process dies."""
    return [sys.executable, "-m", "pipeline.reproduction.guard", str(os.getpid()), *cmd]


def finished(out: Path, summary: str = "summary.json") -> dict | None:
    """The summary a finished child run left in ``out``, or ``None``."""
    path = Path(out) / summary
    return json.loads(path.read_text()) if path.is_file() else None


def run_child(name: str, argv: list[str], out: Path, summary: str = "summary.json", resume: bool = False) -> dict:
    """Run ``recipes/<name>.py argv`` (which must write to ``out``) as a guarded child and return its summary; with
    ``resume`` (or when this process already ran it), a summary already in ``out`` is returned without running
    anything."""
    if (resume or Path(out).resolve() in _FINISHED) and (done := finished(out, summary)) is not None:
        return done
    if resume and (Path(out) / "config.json").is_file() and name in RESUMABLE:
        argv = ["--resume", str(out)]  # a child stopped midway goes on from its own checkpoint or finished part
    install_handlers()
    cmd = [sys.executable, str(recipe_path(name)), *argv]
    env = dict(os.environ, PYTHONWARNINGS=os.environ.get("PYTHONWARNINGS", "ignore"))
    proc = subprocess.Popen(
        guarded(cmd),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        env=env,
        start_new_session=True,
    )
    _RUNNING.add(proc)
    try:
        stdout, stderr = proc.communicate()
    finally:
        _RUNNING.discard(proc)
    if Path(out).is_dir():
        (Path(out) / "command.log").write_text(f"$ {shlex.join(cmd)}\n{stdout}{stderr}")
    if proc.returncode != 0:
        last = (stderr.strip().splitlines() or stdout.strip().splitlines() or ["(no output)"])[-1]
        raise RecipeFailed(f"{shown_command(name, argv)} exited {proc.returncode}: {last}")
    _FINISHED.add(Path(out).resolve())
    return json.loads((Path(out) / summary).read_text())


def run_recipe_child(name: str, cfg, resume: bool = False) -> dict:
    """:func:`run_child` with every field of ``cfg`` as a flag (``cfg.out`` is the run directory)."""
    return run_child(name, config_argv(cfg), Path(cfg.out), resume=resume)


def run_recipe_children(name: str, cfgs: list, resume: bool = False, workers: int = 1) -> list[dict]:
    """:func:`run_recipe_child` for each of ``cfgs``, ``workers`` at a time (threads that each wait on one guarded
    child), in order; a run directory given twice runs once."""
    install_handlers()  # from the main thread, before any worker starts a child
    unique = {str(Path(c.out)): c for c in cfgs}
    with ThreadPoolExecutor(max(1, min(workers, len(unique)))) as pool:
        results = pool.map(lambda c: run_recipe_child(name, c, resume), unique.values())
        done = dict(zip(unique, results, strict=True))
    return [done[str(Path(c.out))] for c in cfgs]
