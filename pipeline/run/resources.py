"""Memory checked before it is taken: estimate what a run's envs, batches and tables will hold, from the
specs and sizes in its config, and refuse the run with one line (a :class:`ConfigError`, exit 2 on the
command line) when the estimate is more than the machine has available, before any run directory exists.

This module knows nothing of envs or learners: they estimate their own needs (an on-policy learner's envs,
batch and evaluations: :func:`pipeline.envs.memory.rollout_needs`; the maze's tables:
``pipeline.algos.tabular_td.memory``) and hand them to :func:`require`.

    >>> need = Need("a table", ("size",), 10**15, "size 10000000")
    >>> try:
    ...     require([need], "cpu", available=16 * 10**9)
    ... except ConfigError as err:
    ...     print(err)
    size 10000000 needs ~1 PB of memory (a table 1 PB), but 16 GB is available in this machine's memory

Any learner can use it: give :func:`require` one :class:`Need` per thing that grows with the config (its
fields by their Python names, the bytes estimated), e.g. a tabular learner's ``Need("Q tables",
("size", "agents"), agents * states * actions * 4, f"size {size} x agents {agents}")``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass

import torch

from pipeline.run.errors import ConfigError


@dataclass(frozen=True)
class Need:
    """Memory one part of a run will take: what it is, the config fields that size it, the bytes, and how the
    refusal names their values (``label``, e.g. ``"num_envs 100000000"``; default: the fields' names)."""

    what: str
    fields: tuple[str, ...]
    bytes: float
    label: str = ""


def human(n: float) -> str:
    """Bytes as a short decimal figure: ``human(2.5e9) == '2.5 GB'``."""
    for unit, size in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def available_bytes(device: torch.device | str = "cpu") -> int:
    """Memory a run can take now: the host's available memory (``MemAvailable``), or a CUDA device's free memory."""
    device = torch.device(device)
    if device.type == "cuda" and torch.cuda.is_available():
        return int(torch.cuda.mem_get_info(device)[0])
    try:  # the kernel's own estimate of what can be allocated without swapping (Linux)
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")  # free pages elsewhere (macOS: no cache)


def require(needs: Iterable[Need], device: torch.device | str = "cpu", available: int | None = None) -> None:
    """Refuse (:class:`ConfigError`, naming the fields of the largest need) when the needs together exceed the
    memory available on ``device`` (``available``: that figure, given, for tests)."""
    needs = [n for n in needs if n.bytes > 0]
    total = sum(n.bytes for n in needs)
    have = available_bytes(device) if available is None else available
    if total <= have:
        return
    top = max(needs, key=lambda n: n.bytes)
    parts = ", ".join(f"{n.what} {human(n.bytes)}" for n in sorted(needs, key=lambda n: -n.bytes))
    where = "on " + str(torch.device(device)) if torch.device(device).type != "cpu" else "in this machine's memory"
    raise ConfigError(
        f"{top.label or ' and '.join(top.fields)} needs ~{human(total)} of memory ({parts}), but {human(have)} is "
        f"available {where}",
        *top.fields,
    )


def device_of(name: str) -> str:
    """The device whose memory a config's ``device`` field takes: a CUDA device's, else the host's (``auto``
    included; an unknown name is refused later, by the device check)."""
    return name if str(name).startswith("cuda") else "cpu"
