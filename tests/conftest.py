import contextlib
import importlib.util
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]

torch.set_num_threads(1)


torch._dynamo.config.cache_size_limit = 10_000  # many engines compile in one test process


def load_recipe(name: str):
    """``(Config, main)`` of ``recipes/<name>.py``, loaded by path (a script: its __main__ block does not run)."""
    key = f"_recipe_{name}"
    if key not in sys.modules:
        spec = importlib.util.spec_from_file_location(key, ROOT / "recipes" / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module  # dataclass and tyro resolve the script's annotations through it
        spec.loader.exec_module(module)
    return sys.modules[key].Config, sys.modules[key].main


def run_recipe(
    name: str,
    *args: str,
    timeout: int = 600,
    check: bool = True,
    env_extra: dict | None = None,
    in_process: bool = True,
) -> subprocess.CompletedProcess:
    """Run ``recipes/<name>.py`` with ``args`` through its command-line entry point: in this process
    (``run_cli``, output captured; ~5 s of imports saved per run) or, with ``in_process=False`` or an
    environment to add, as a subprocess from the repository root. Returns a ``CompletedProcess``."""
    if in_process and env_extra is None:
        from pipeline.run.cli import run_cli

        config, main = load_recipe(name)
        out, err, code = io.StringIO(), io.StringIO(), 0
        cwd = os.getcwd()
        os.chdir(ROOT)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                # as the script's __main__ block: with the recipe's flag-dependent defaults where it has them
                run_cli(config, main, list(args), defaults=getattr(sys.modules[f"_recipe_{name}"], "defaults", None))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        finally:
            os.chdir(cwd)
        proc = subprocess.CompletedProcess([name, *args], code, out.getvalue(), err.getvalue())
        if check and code != 0:
            raise AssertionError(
                f"{name} exited {code}\nstdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
            )
        return proc
    env = dict(os.environ, PYTHONWARNINGS="ignore", OMP_NUM_THREADS="1", **(env_extra or {}))
    proc = subprocess.run(
        [sys.executable, str(ROOT / "recipes" / f"{name}.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
        env=env,
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{name} exited {proc.returncode}\nstdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
        )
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


# The longest tests of the default run, started first: with two xdist workers a long test collected last
# (the notebooks sort after everything) would run alone at the end while the other worker idles.
LONGEST_FIRST = (
    "test_notebooks.py",
    "test_sweep.py::test_quick_coursework_sweep",
    "test_a2c.py::test_sigint_and_kill_9",
    "test_qmaze.py::test_a_run_over_sizes_resumes",
    "test_compare_algorithms.py::test_quick",
    "test_comparison_recipes.py::test_policy_comparison_and",
)


def pytest_collection_modifyitems(config, items):
    def rank(item):
        return next((k for k, name in enumerate(LONGEST_FIRST) if name in item.nodeid), len(LONGEST_FIRST))

    items.sort(key=rank)  # stable: the rest keep their order
