"""Convert the ``.pt`` files of a run you trust into files that load without running code.

    python -m pipeline.run.convert_checkpoint RUN_DIR [RUN_DIR ...]

Every file this project reads back loads with ``torch.load(weights_only=True)``
(:func:`pipeline.run.checkpoint.safe_load`), which refuses a pickle naming anything other than tensors and plain
data; a file of another origin (NumPy arrays, scalars or RNG objects, say) is refused with one line that points
here. This command opens each ``*.pt`` of ``RUN_DIR`` that ``safe_load`` refuses **with** ``weights_only=False``
-- so a crafted file runs its code here: use it only on files you trust, never on a run directory someone sent
you -- turns NumPy arrays into tensors (lists for strings or objects), NumPy scalars into Python numbers, NumPy
generators into their plain ``bit_generator.state`` and TensorDicts into dicts of tensors, checks that the result
loads with ``weights_only=True``, and replaces the file atomically. A file that already loads safely is left as it
is; one holding anything else is refused with one line and left unchanged (exit status 2).
"""

from __future__ import annotations

import dataclasses
import io
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import torch
import tyro
from tensordict import TensorDictBase

from pipeline.run.checkpoint import safe_load
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import atomic_write_bytes

_PLAIN = (str, bytes, int, float, complex, bool, type(None), torch.dtype, torch.device, torch.Size)


def to_plain(obj: Any, where: str = "") -> Any:
    """``obj`` with its NumPy values and TensorDicts as tensors and plain data (see the module docstring); refuses
    anything else that is not a tensor, a plain value or a dict/list/tuple of them, naming where it is."""
    if isinstance(obj, torch.Tensor):
        return obj
    if type(obj) in _PLAIN:  # exactly: np.float64 is a float, and pickles as NumPy's
        return obj
    if isinstance(obj, TensorDictBase):
        return to_plain(obj.to_dict(), where)
    if isinstance(obj, np.ndarray):
        try:
            return torch.from_numpy(np.ascontiguousarray(obj).copy())
        except TypeError:  # strings, objects: no tensor dtype
            return to_plain(obj.tolist(), where)
    if isinstance(obj, np.generic):
        return to_plain(obj.item(), where)
    if isinstance(obj, np.random.Generator):
        return to_plain(obj.bit_generator.state, where)
    if isinstance(obj, np.random.BitGenerator):
        return to_plain(obj.state, where)
    if isinstance(obj, dict):
        items = ((to_plain(k, where), to_plain(v, f"{where}/{k}")) for k, v in obj.items())
        return OrderedDict(items) if isinstance(obj, OrderedDict) else dict(items)
    if isinstance(obj, (list, tuple)):
        values = [to_plain(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        return values if isinstance(obj, list) else tuple(values)
    raise ConfigError(
        f"cannot convert {type(obj).__module__}.{type(obj).__qualname__} at {where or 'the top'}: "
        "not NumPy, a TensorDict, a tensor or plain data"
    )


def convert_file(path: Path) -> bool:
    """Convert one file in place (see the module docstring); False if it already loads safely."""
    try:
        safe_load(path, "file")
        return False
    except ConfigError:
        pass
    try:
        old = torch.load(path, weights_only=False, map_location="cpu")  # the trusted file's own pickle
    except Exception as err:
        raise ConfigError(
            f"{str(path)!r} is unreadable even as a full pickle ({type(err).__name__}): "
            "truncated, or not written by torch.save"
        ) from None
    try:
        new = to_plain(old)
    except ConfigError as err:
        raise ConfigError(f"{str(path)!r}: {err}") from None
    buf = io.BytesIO()
    torch.save(new, buf)
    try:  # what is written loads safely
        torch.load(io.BytesIO(buf.getvalue()), weights_only=True)
    except Exception as err:
        raise ConfigError(
            f"{str(path)!r}: the converted file would still be refused ({type(err).__name__}); left unchanged"
        ) from None
    atomic_write_bytes(path, buf.getvalue())
    return True


def convert_run(run_dir: str | Path) -> list[Path]:
    """Convert every ``*.pt`` of ``run_dir`` that does not load safely; returns the files rewritten."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{str(run_dir)!r} is not a directory")
    files = sorted(run_dir.glob("*.pt"))
    if not files:
        raise ConfigError(f"{str(run_dir)!r} has no .pt files")
    return [f for f in files if convert_file(f)]


@dataclasses.dataclass
class Config:
    """Convert the .pt files of run directories you trust (never others': this unpickles them)."""

    run_dirs: tyro.conf.Positional[tuple[Path, ...]]
    """Run directories (their checkpoint.pt, last_model.pt, best_model.pt, ...)."""


def main(cfg: Config) -> None:
    if not cfg.run_dirs:
        raise ConfigError("give the run directories to convert: python -m pipeline.run.convert_checkpoint RUN_DIR")
    for run_dir in cfg.run_dirs:
        done = convert_run(run_dir)
        names = ", ".join(f.name for f in done)
        print(f"{run_dir}: converted {names}" if done else f"{run_dir}: every .pt file already loads safely")


if __name__ == "__main__":
    from pipeline.run.cli import run_cli

    run_cli(Config, main)
