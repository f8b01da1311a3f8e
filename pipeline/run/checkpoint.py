"""Checkpoints that survive a kill (atomic writes), files read back without running code, and signals that end
a run cleanly."""

from __future__ import annotations

import pickle
import re
import signal
import warnings
from pathlib import Path
from typing import Any

import tensordict  # noqa: F401  (registers its containers with torch's weights-only unpickler: see safe_load)
import torch

from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_torch

CHECKPOINT = "checkpoint.pt"


def safe_load(path: str | Path, what: str) -> Any:
    """Read a file written with ``torch.save`` without running any code from it.

    ``torch.load(path, weights_only=True, map_location="cpu")``: torch's weights-only unpickler rebuilds
    tensors, storages, dtypes, ``torch.Size``, plain containers (dict, ``OrderedDict``, list, tuple, set) and
    scalars (str, bytes, int, float, bool, None), and refuses every other global a pickle names, so no
    ``__reduce__`` of a crafted file is ever called. The only globals allowed beyond torch's own are the ones
    tensordict registers for its containers when imported (``TensorDict``, ``NonTensorData``, ...: rebuilt from
    tensors and plain data, importing nothing a file names); this project adds none
    (``torch.serialization.add_safe_globals`` is not called). Tensors come back on the CPU.

    Args:
        path: the file.
        what: its role, for the error message (``"checkpoint"``, ``"model"``, ...).

    Raises:
        ConfigError: one line naming the file, when it holds something other than tensors and plain data or is
            unreadable (missing, truncated, not a torch file).
    """
    path = Path(path)
    try:
        with warnings.catch_warnings():  # a raw pickle of another protocol: refused below, without a warning
            warnings.filterwarnings("ignore", message="Detected pickle protocol")
            return torch.load(path, weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as err:
        problem = (
            f"holds something other than tensors and plain data ({_refused(err)}), so it is not loaded "
            "(unpickling it could run code)"
        )
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(path)!r} does not exist") from None
    except Exception as err:  # torch raises many kinds for a truncated or foreign file
        first = (str(err).strip().splitlines() or [""])[0][:120]
        problem = f"is unreadable ({type(err).__name__}{': ' + first if first else ''}; truncated, or not torch's)"
    raise ConfigError(f"{what} {str(path)!r} {problem}") from None


def _refused(err: Exception) -> str:
    """What torch's weights-only unpickler refused, from its message (``GLOBAL os.system``, an operand, ...)."""
    found = re.search(r"WeightsUnpickler error:\s*(.*?)(?: was not an allowed global|\n\n|$)", str(err), re.S)
    detail = " ".join((found.group(1) if found else "").split()).replace("Unsupported global: GLOBAL ", "")
    return f"it names {detail}" if detail and " " not in detail else (detail[:120] or "refused by torch")


def save_checkpoint(run_dir: Path, state: dict[str, Any]) -> Path:
    """Atomically write ``state`` (plus torch's RNG state) to ``<run_dir>/checkpoint.pt``."""
    path = Path(run_dir) / CHECKPOINT
    save_torch(path, {**state, "torch_rng": torch.get_rng_state()})
    return path


def load_checkpoint(run_dir: Path) -> dict[str, Any]:
    """Read ``<run_dir>/checkpoint.pt`` with :func:`safe_load` (tensors on the CPU: loading a state dict copies
    them to the model's device); the caller restores torch's RNG with :func:`restore_rng`."""
    path = Path(run_dir) / CHECKPOINT
    if not path.exists():
        raise ConfigError(f"resume {str(run_dir)!r} has no {CHECKPOINT}", "resume")
    return safe_load(path, "checkpoint")


def restore_rng(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch_rng"])


class StopRequest:
    """While active, SIGINT and SIGTERM set :attr:`signum` instead of killing the process.

    The training loop checks :attr:`requested` after each update, saves a checkpoint and
    exits; a second signal falls back to the default behaviour (immediate stop).
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _handler(self, signum, frame):
        if self.signum is not None:
            for sig, prev in self._previous.items():
                signal.signal(sig, prev)
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread (e.g. inside a Ray worker thread)
                pass
        return self

    def __exit__(self, *exc):
        for sig, prev in self._previous.items():
            signal.signal(sig, prev)
        return False


def env_state(env) -> dict | None:
    """The state a resumed run needs of a torch env (``BatchedPhysicsEnv``: CartPole, Pendulum), under any
    transforms; None for gymnasium ones, which cannot be restored mid-episode."""
    base = getattr(env, "base_env", env)
    return base.env_state_dict() if hasattr(base, "env_state_dict") else None


def load_env_state(env, state: dict | None, collector=None) -> None:
    """Restore :func:`env_state`'s output; with ``collector``, also make it start its next batch from that state
    (TorchRL's public ``Collector.reset``, passing the torch env's ``keep_state``), so a resumed run continues its
    episodes exactly where the checkpoint left them."""
    if state is not None:
        getattr(env, "base_env", env).load_env_state_dict(state)
        if collector is not None:
            collector.reset(keep_state=True)
