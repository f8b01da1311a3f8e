import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]

torch.set_num_threads(1)


def run_recipe(name: str, *args: str, timeout: int = 600, check: bool = True,
               env_extra: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``recipes/<name>.py`` as a subprocess from the repository root."""
    env = dict(os.environ, PYTHONWARNINGS="ignore", OMP_NUM_THREADS="1", **(env_extra or {}))
    proc = subprocess.run([sys.executable, str(ROOT / "recipes" / f"{name}.py"), *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"{name} exited {proc.returncode}\nstdout:\n{proc.stdout[-3000:]}\n"
                             f"stderr:\n{proc.stderr[-3000:]}")
    return proc


def read_json(path) -> dict:
    return json.loads(Path(path).read_text())


@pytest.fixture
def recipe():
    return run_recipe


def processes_with_token(token: str) -> set[int]:
    """Pids of this machine's processes whose environment carries ``PIPELINE_TEST_TOKEN=token``: the
    processes a test started (and their descendants, Ray's included), never anyone else's."""
    mine = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if f"PIPELINE_TEST_TOKEN={token}".encode() in (entry / "environ").read_bytes().split(b"\0"):
                mine.add(int(entry.name))
        except OSError:
            continue
    return mine
