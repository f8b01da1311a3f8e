"""Run directories: where a run's config, events, summary and plots go, written atomically."""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import torch

from pipeline.run.errors import ConfigError
from pipeline.run.runtime import run_record

_MARKERS = ("config.json", "summary.json")


def default_run_dir(recipe: str) -> Path:
    """``runs/<recipe>/<UTC timestamp>``."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S-%f")
    return Path("runs") / recipe / stamp


def prepare_run_dir(out: str | Path | None, recipe: str, overwrite: bool = False) -> Path:
    """Create the run directory, refusing one that holds an earlier run unless ``overwrite``.

    Args:
        out: the directory, or ``None`` for :func:`default_run_dir`.
        recipe: the recipe's name, used for the default.
        overwrite: allow writing into a directory that already holds a run.
    """
    path = Path(out) if out is not None else default_run_dir(recipe)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"out {str(path)!r} exists and is not a directory", "out")
    if not overwrite and any((path / m).exists() for m in _MARKERS):
        raise ConfigError(
            f"out {str(path)!r} already holds a run (config.json or summary.json); "
            "choose another directory or pass overwrite",
            "out",
            "overwrite",
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"out {str(path)!r} cannot be created: {err.strerror or err}", "out") from None
    if not os.access(path, os.W_OK):
        raise ConfigError(f"out {str(path)!r} is not writable", "out")
    return path


LOCK = ".writer.lock"


def acquire_lock(run_dir: Path) -> Path:
    """Take ``<run_dir>/.writer.lock`` for this process: one writer per run directory.

    A lock held by a live process is refused with one line naming its pid; a stale one (its pid
    dead) is taken over. :func:`release_lock` (also called at exit) removes it."""
    import atexit

    lock = Path(run_dir) / LOCK
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and pid != os.getpid() and _alive(pid):
                raise ConfigError(
                    f"{str(run_dir)!r} is in use by process {pid} (a run is writing there); "
                    "wait for it or choose another out",
                    "out",
                ) from None
            lock.unlink(missing_ok=True)  # stale: its writer is gone
            continue
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()}\n")
        atexit.register(release_lock, run_dir)
        return lock
    raise ConfigError(f"could not take the lock {str(lock)!r}")


def release_lock(run_dir: Path) -> None:
    lock = Path(run_dir) / LOCK
    try:
        if int(lock.read_text().strip() or 0) == os.getpid():
            lock.unlink()
    except (OSError, ValueError):
        pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(dataclasses.asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, torch.Tensor):
        return _jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return _jsonable(obj.item())
    return obj


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a run file gets the user's usual mode
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON (tensors, dataclasses, paths converted; NaN -> null)."""
    text = json.dumps(_jsonable(obj), indent=2, allow_nan=False)
    atomic_write_bytes(path, (text + "\n").encode())


def write_text(path: str | Path, text: str) -> None:
    """Atomically write a text file."""
    atomic_write_bytes(path, text.encode())


def save_figure(fig, path: str | Path) -> None:
    """Atomically save a matplotlib figure as PNG and close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def save_torch(path: str | Path, obj: Any) -> None:
    """Atomically ``torch.save`` an object."""
    import io

    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


def write_config(run_dir: Path, cfg: Any, seed: int, device: torch.device | str) -> dict:
    """Write ``config.json``: the resolved config plus seed, device and library versions."""
    record = {"config": _jsonable(cfg), **run_record(seed, device)}
    write_json(run_dir / "config.json", record)
    return record


def read_config(run_dir: str | Path, config_cls: type, recipe: str, legacy: dict | None = None, **fixed: Any):
    """The config a run directory stores (``config.json``, from :func:`write_config`) as ``config_cls``: the one
    resume reader of the recipes.

    Lists are read back as tuples and fields ``config_cls`` does not have are dropped; ``legacy`` gives the values
    of fields a run of an earlier version did not store (that version's behaviour); ``out`` and ``resume`` point
    at ``run_dir``, then ``fixed`` is applied. A directory without a readable run config is refused.
    """
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise ConfigError(f"resume {str(run_dir)!r} has no config.json", "resume")
    fields = {f.name for f in dataclasses.fields(config_cls)}
    try:
        stored = json.loads(path.read_text())["config"]
        stored = {k: tuple(v) if isinstance(v, list) else v for k, v in stored.items() if k in fields}
        return config_cls(**{**(legacy or {}), **stored, "out": Path(run_dir), "resume": Path(run_dir), **fixed})
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise ConfigError(f"resume {str(run_dir)!r}: config.json is not a {recipe} run config", "resume") from None
