"""Run directories: where a run's config, events, summary and plots go, written atomically."""

from __future__ import annotations

import atexit
import dataclasses
import datetime
import json
import math
import os
import socket
import sys
import tempfile
import time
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

# Open lock files by resolved run directory: (fd, pid of the process that took it). The fd stays open for
# the run's life because closing it would drop the lock.
_HELD: dict[Path, tuple[int, int]] = {}


def acquire_lock(run_dir: str | Path) -> Path:
    """Take ``<run_dir>/.writer.lock`` for this process: one writer per run directory.

    The lock is the OS's (``flock``; ``msvcrt.locking`` on Windows) on the open file, held until
    :func:`release_lock` (also called at exit) or until the process ends in any way, ``kill -9`` included:
    the kernel drops it, so no stale lock is left to judge. The file holds the writer's host and pid, read only
    for the refusal, which names them in one line. Taking a lock this process already holds returns at once.

    On NFS, Linux maps ``flock`` to the server's byte-range locks, so the lock holds across machines where the
    server supports locking; a share mounted with ``nolock`` or ``local_lock=flock`` keeps the lock on each machine
    alone, and a holder's machine that stops answering keeps the lock until the server drops its locks (the
    NFSv4 lease ends, or the machine restarts).
    """
    key = Path(run_dir).resolve()
    lock = Path(run_dir) / LOCK
    if key in _HELD and _HELD[key][1] == os.getpid():
        return lock
    for _ in range(100):
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            taken = _try_lock(fd)
        except OSError as err:  # e.g. an NFS share whose server runs no lock service
            os.close(fd)
            raise ConfigError(f"{str(lock)!r} cannot be locked: {err.strerror or err}", "out") from None
        if not taken:
            holder = _read_holder(fd)
            os.close(fd)
            raise ConfigError(
                f"{str(run_dir)!r} is in use by {holder} (a run is writing there); wait for it or choose another out",
                "out",
            )
        if _same_file(fd, lock):
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, f"{os.getpid()}\n{socket.gethostname()}\n".encode())
            _HELD[key] = (fd, os.getpid())
            atexit.register(release_lock, run_dir)
            return lock
        # the holder released and removed the file between our open and our lock: take the new one
        _unlock(fd)
        os.close(fd)
    raise ConfigError(f"could not take the lock {str(lock)!r}", "out")


def release_lock(run_dir: str | Path) -> None:
    """Drop this process's lock on ``run_dir`` and remove the file; a lock it does not hold is left alone."""
    key = Path(run_dir).resolve()
    fd, pid = _HELD.get(key, (-1, -1))
    if pid != os.getpid():  # a forked child shares the fd; unlocking there would free the parent's lock
        return
    del _HELD[key]
    if sys.platform != "win32":
        # removed while still locked, so a waiter that then locks the old file sees it gone and retries
        (key / LOCK).unlink(missing_ok=True)
    _unlock(fd)
    os.close(fd)


def _read_holder(fd: int) -> str:
    # the holder writes right after it locks, so a taker that comes between the two waits a moment for the text
    for _ in range(50):
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            text = os.read(fd, 4096).decode()
            pid, host = text.split()
            if text.endswith("\n"):
                return f"process {int(pid)} on {host}"
        except (OSError, ValueError):
            pass
        time.sleep(0.01)
    return "another process"


def _same_file(fd: int, path: Path) -> bool:
    try:
        on_disk = os.stat(path)
    except FileNotFoundError:
        return False
    held = os.fstat(fd)
    return (held.st_dev, held.st_ino) == (on_disk.st_dev, on_disk.st_ino)


if sys.platform == "win32":
    import msvcrt

    # a byte far past the text, so that a refused taker can still read the holder's host and pid
    _WIN_OFFSET = 1 << 30

    def _try_lock(fd: int) -> bool:
        os.lseek(fd, _WIN_OFFSET, os.SEEK_SET)
        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True

    def _unlock(fd: int) -> None:
        os.lseek(fd, _WIN_OFFSET, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_UNLCK, 1)

else:
    import fcntl

    def _try_lock(fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True

    def _unlock(fd: int) -> None:
        fcntl.flock(fd, fcntl.LOCK_UN)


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


def read_config(run_dir: str | Path, config_cls: type, recipe: str, **fixed: Any):
    """The config a run directory stores (``config.json``, from :func:`write_config`) as ``config_cls``: the one
    resume reader of the recipes.

    Lists are read back as tuples; ``out`` and ``resume`` point at ``run_dir``, then ``fixed`` is applied. A
    directory without a readable run config is refused, and so is a config that lacks a field of ``config_cls``
    or holds one it does not know: a run of another version, whose behaviour this one would change silently (the
    project has had no release: such a run is run again, not converted).
    """
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise ConfigError(f"resume {str(run_dir)!r} has no config.json", "resume")
    fields = {f.name for f in dataclasses.fields(config_cls)}
    try:
        stored = json.loads(path.read_text())["config"]
        missing, unknown = sorted(fields - set(stored)), sorted(set(stored) - fields)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise ConfigError(f"resume {str(run_dir)!r}: config.json is not a {recipe} run config", "resume") from None
    if missing or unknown:
        names = ", ".join([*(f"no {k}" for k in missing), *(f"an unknown {k}" for k in unknown)][:4])
        raise ConfigError(
            f"resume {str(run_dir)!r} is a {recipe} run of another version ({names}); start it again with this one",
            "resume",
        )
    try:
        stored = {k: tuple(v) if isinstance(v, list) else v for k, v in stored.items()}
        return config_cls(**{**stored, "out": Path(run_dir), "resume": Path(run_dir), **fixed})
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise ConfigError(f"resume {str(run_dir)!r}: config.json is not a {recipe} run config", "resume") from None
