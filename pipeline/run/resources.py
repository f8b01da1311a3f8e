"""Memory checked before it is taken: estimate what a run's envs, batches and tables will hold, from the
specs and sizes in its config, and refuse the run with one line (a :class:`ConfigError`, exit 2 on the
command line) when the estimate is more than the machine has available, before any run directory exists.

The estimates are upper-ish: the per-copy and per-frame constants below were measured on this project's
envs (peak resident memory while a batch of 500,000 CartPole frames was collected, advantaged and
back-propagated: ~2.1 kB a frame, against ~2.7 kB estimated), so a run refused here would have needed at
least about that much. A run that fits is not slowed: the check costs one probe of the env's spaces.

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

import functools
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import torch

from pipeline.run.errors import ConfigError

# Host bytes one env copy holds (its state row, counters and its own numpy Generator, ~0.9 kB): measured as
# resident memory over 100,000 copies of the torch CartPole (~2.6 kB); a gymnasium copy (its Python objects,
# spaces and wrappers) is far larger
ENV_COPY_BYTES = {"torch": 2_600, "gym": 40_000}
# A batch's TensorDict is held ~6 times at its peak (the Collector's per-step tensordicts, the stacked batch,
# the critic's vmapped copies in GAE, the loss's copies)
BATCH_COPIES = 6
# Activations and their gradients per frame and hidden unit, in float32: the critic on the observation and the
# next one in GAE, the actor and the critic in the loss's forward and backward
ACTIVATION_PASSES = 4
FLOAT = 4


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


@functools.cache
def _space_sizes(env_id: str) -> tuple[int, int, bool]:
    """``(observation width, action width, discrete)`` of a gymnasium id, from one probe."""
    import gymnasium as gym

    probe = gym.make(env_id)
    obs, act = probe.observation_space, probe.action_space
    probe.close()
    if isinstance(act, gym.spaces.Discrete):
        return int(math.prod(obs.shape or (1,))), int(act.n), True
    return int(math.prod(obs.shape or (1,))), int(math.prod(act.shape or (1,))), False


def frame_bytes(env_id: str, hidden: Sequence[int] = ()) -> int:
    """Bytes one collected frame holds at a batch's peak: its TensorDict (root and next: observation, step count,
    return, the three done flags; action, reward, the actor's outputs, value, next value, advantage, target)
    times :data:`BATCH_COPIES`, plus the networks' activations (``hidden`` widths, actor and critic)."""
    obs, act, discrete = _space_sizes(env_id)
    entry = 2 * (obs * FLOAT + 8 + FLOAT + 3)  # root and next
    entry += (8 if discrete else act * FLOAT) + FLOAT  # action, reward
    entry += (act if discrete else 2 * act) * FLOAT + FLOAT  # logits or loc and scale, log-prob
    entry += 4 * FLOAT  # value, next value, advantage, target
    return BATCH_COPIES * entry + ACTIVATION_PASSES * sum(hidden) * FLOAT


def env_bytes(env_id: str, copies: int, backend: str = "auto") -> int:
    """Host bytes of ``copies`` env copies on ``backend`` (auto: torch for the ids that have a torch env)."""
    from pipeline.envs.factory import TORCH_ENVS

    kind = "torch" if backend == "torch" or (backend == "auto" and env_id in TORCH_ENVS) else "gym"
    return copies * ENV_COPY_BYTES[kind]


def rollout_needs(
    env_id: str,
    *,
    envs: tuple[str, int],
    batch: tuple[tuple[str, ...], int, str],
    hidden: Sequence[int],
    backend: str,
    eval_episodes: int,
    test_episodes: int,
) -> list[Need]:
    """The needs of an on-policy learner: its training envs (``envs``: the field and its value), one batch
    (``batch``: its fields, its frames and how to name them), and its evaluations and test (as many copies as the
    larger of ``eval_episodes`` and ``test_episodes``, played to the time limit, each frame kept)."""
    from pipeline.envs import time_limit

    (env_field, copies), (batch_fields, frames, batch_label) = envs, batch
    evals = max(eval_episodes, test_episodes)
    steps = time_limit(env_id) or 1_000
    evaluation = env_bytes(env_id, evals, backend) + evals * steps * frame_bytes(env_id) / BATCH_COPIES
    return [
        Need(f"{copies:,} training envs", (env_field,), env_bytes(env_id, copies, backend), f"{env_field} {copies}"),
        Need(f"a batch of {frames:,} frames", batch_fields, frames * frame_bytes(env_id, hidden), batch_label),
        Need(
            f"{evals:,} evaluation episodes",
            ("eval_episodes", "test_episodes"),
            evaluation,
            f"eval_episodes {eval_episodes} / test_episodes {test_episodes}",
        ),
    ]


def device_of(name: str) -> str:
    """The device whose memory a config's ``device`` field takes: a CUDA device's, else the host's (``auto``
    included; an unknown name is refused later, by the device check)."""
    return name if str(name).startswith("cuda") else "cpu"
