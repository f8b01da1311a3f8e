"""Memory a maze size takes, estimated before anything is built, so that a size that does not fit is refused
with one line (:func:`pipeline.run.resources.require`) before any run directory exists.

What grows with the size ``n`` (``S = n**2`` states, ``E <= n - 2`` possible entrances): the exact solvers
hold the reward of every (state, move) once per entrance of a chunk (the -5 for stepping back onto this episode's
entrance; :mod:`pipeline.tabular.variants` solves ``CHUNK_ELEMENTS // S`` entrances at a time), float64, about
:data:`SOLVER_COPIES` times at the peak of a value-iteration sweep (rewards, expected rewards per action, the gathered
next values, the backup), and the sparse LU factors of the policies they evaluate (:data:`LU_BYTES`, measured: the
judge's peak less its chunk at sizes 200-500); the transition table ``[S, 4, 4]`` (next state, probability, reward,
the engine's copies); the Q table and the Dyna model's ``slots`` outcomes per pair.
"""

from __future__ import annotations

from pipeline.run.resources import Need, require
from pipeline.tabular.variants import CHUNK_ELEMENTS

SOLVER_COPIES = 6
LU_BYTES = 10_000  # per state
TABLE_BYTES = 16 * (8 + 8 + 8 + 1 + 1 + 8 + 8)  # per state: 16 (action, outcome) pairs of the [S, 4, 4] tensors
SLOT_BYTES = 8 + 8 + 8 + 1  # per (state, action, slot) of the Dyna model: next state, count, reward sum, end


def size_needs(size: int, model_slots: int, planning: int) -> list[Need]:
    """The memory needs of one maze size (upper-ish estimates, see the module docstring)."""
    states, entrances = size * size, max(size - 2, 1)
    chunk = min(entrances, max(1, CHUNK_ELEMENTS // states))
    label = f"size {size}"
    needs = [
        Need(
            f"the exact solvers ({chunk} of {entrances} entrance variants at a time x {states:,} states)",
            ("sizes",),
            SOLVER_COPIES * chunk * states * 4 * 8 + LU_BYTES * states,
            label,
        ),
        Need("the transition table", ("sizes",), states * TABLE_BYTES, label),
    ]
    if planning:
        needs.append(Need("the Dyna model", ("sizes", "model_slots"), states * 4 * model_slots * SLOT_BYTES, label))
    return needs


def check_sizes(sizes, model_slots: int, planning: int, available: int | None = None) -> None:
    """Refuse the largest of ``sizes`` if its needs exceed the memory available (sizes run one after another)."""
    require(size_needs(max(sizes), model_slots, planning), "cpu", available=available)
