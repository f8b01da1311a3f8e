"""Memory an on-policy learner's envs, batches and evaluations will hold, estimated from the env's spaces and the
config's sizes, as :class:`~pipeline.run.resources.Need` s for :func:`~pipeline.run.resources.require`.

The estimates are upper-ish: the per-copy and per-frame constants below are measured on this project's envs
(docs/benchmarks.md, "Memory estimates"), so a run refused here would have needed at least about that much. A run
that fits is not slowed: the check costs one probe of the env's spaces.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

from pipeline.envs.factory import TORCH_ENVS, time_limit
from pipeline.run.resources import Need

# Host bytes one env copy holds (its state row, counters and its own numpy Generator; a gymnasium copy also its
# Python objects, spaces and wrappers), measured (docs/benchmarks.md, "Memory estimates")
ENV_COPY_BYTES = {"torch": 2_600, "gym": 40_000}
# A batch's TensorDict is held ~6 times at its peak (the Collector's per-step tensordicts, the stacked batch,
# the critic's vmapped copies in GAE, the loss's copies)
BATCH_COPIES = 6
# Activations and their gradients per frame and hidden unit, in float32: the critic on the observation and the
# next one in GAE, the actor and the critic in the loss's forward and backward
ACTIVATION_PASSES = 4
FLOAT = 4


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
