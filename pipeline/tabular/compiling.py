"""When the tabular engine compiles its loops: on request, or by an estimate of what compiling saves; and the
fall-back to the same loops run eagerly where compilation fails."""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from typing import Any

import torch

# a cold compile of the loop and the planning loop takes 5-20 s here and an eager call 30-200x a compiled one
# (docs/benchmarks.md): the estimate ``compile=None`` decides by
COMPILE_SECONDS, EAGER_SLOWDOWN = 8.0, 30.0


class CompiledLoops:
    """The compile side of :class:`~pipeline.tabular.engine.TabularEngine`: ``self._loop`` (one call's scan)
    and ``self._plan_loop`` (its planning rounds), run as ``self._call`` and ``self._plan``."""

    # the engine's fields and loops this side uses (set by TabularEngine)
    table: torch.Tensor
    state: dict[str, torch.Tensor]
    model: Any
    planning: int
    num_envs: int
    num_uniforms: int
    steps_per_call: int
    compiled: bool
    auto: bool
    compile_seconds: float
    _loop: Callable[..., Any]
    _plan_loop: Callable[..., Any]
    _call: Callable[..., Any]
    _plan: Callable[..., Any]
    _limit: Callable[[int | None], torch.Tensor]
    _rates: Callable[[float, float, float], torch.Tensor]

    @property
    def finished(self) -> int:
        raise NotImplementedError

    def _compile(self) -> None:
        opts: dict[str, Any] = {"cpp_wrapper": True}
        self.compiled, self.auto = True, False
        self._call = torch.compile(self._loop, dynamic=False, fullgraph=True, options=opts)
        if self.planning:
            self._plan = torch.compile(self._plan_loop, dynamic=False, fullgraph=True, options=opts)

    def compile_now(self) -> float:
        """Compile the loops (one call on throwaway copies, no random numbers drawn); returns its seconds.

        Where compilation fails (no C++ compiler, say) the engine warns once and runs the same
        loops eagerly: the same numbers, slower (``self.compiled`` then reads False). An engine built with
        ``compile=None`` compiles here (when :meth:`run_call` finds it pays)."""
        if self.auto:
            self._compile()
        if not self.compiled:
            return 0.0
        t0 = time.perf_counter()
        dev = self.table.device
        u = torch.zeros(self.steps_per_call, self.num_uniforms, self.num_envs, device=dev)
        try:
            self._call(
                self.table.clone(),
                *(v.clone() for v in self.state.values()),
                u,
                self._limit(None),
                self._rates(0.0, 0.0, 0.0),
            )
            if self.planning:
                up = torch.zeros(self.steps_per_call, self.planning * self.num_envs, device=dev)
                self._plan(
                    self.table.clone(),
                    self.state["visits"],
                    *(t.clone() for t in self.model.tensors()),
                    up,
                    torch.tensor(False, device=dev),
                )
        except Exception as err:  # inductor raises many kinds; the eager loop is the same computation
            first = (str(err).strip().splitlines() or [type(err).__name__])[0][:200]
            warnings.warn(
                f"torch.compile of the tabular engine failed ({type(err).__name__}: {first}); "
                "running it eagerly (same numbers, slower)",
                RuntimeWarning,
                stacklevel=2,
            )
            self.compiled, self._call, self._plan = False, self._loop, self._plan_loop
        seconds = time.perf_counter() - t0
        self.compile_seconds += seconds
        return seconds

    def _compile_pays(self, seconds: float, episodes_before: int, episodes: int | None) -> bool:
        """After an eager call of ``seconds``: would the calls still to run, at the episodes this call finished,
        cost more eagerly than compiling (:data:`COMPILE_SECONDS`) and running them compiled
        (:data:`EAGER_SLOWDOWN` times faster)?"""
        if episodes is None:
            return True
        per_call = self.finished - episodes_before
        left = max(episodes - self.finished, 0)
        if left == 0:
            return False
        calls = left / per_call if per_call > 0 else math.inf
        return calls * seconds > COMPILE_SECONDS + calls * seconds / EAGER_SLOWDOWN
