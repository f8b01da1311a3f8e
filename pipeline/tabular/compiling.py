"""When the tabular engine compiles its loops: on request, or by an estimate of what compiling saves; and the
fall-back to the same loops run eagerly where compilation fails."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Any

import torch

# what compiling the loop costs and how much slower an eager call of the default maze is than a compiled one, as
# measured (docs/benchmarks.md, "QMaze and toy-text"): the estimates ``compile=None`` decides by
COMPILE_SECONDS, EAGER_SLOWDOWN = 8.0, 6.0
# inductor's FX graph cache refuses higher-order ops unless marked: ``scan``'s body graphs are part of the cache
# key (they are submodules of the graph it hashes), so a cached loop is the loop traced and a warm compile reuses
# it. Set only around the engine's own first calls.
_SCAN_CACHEABLE = {"torch.ops.higher_order.scan": torch.__version__}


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
    eager_seconds: float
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
            marked = {**torch._inductor.config.unsafe_marked_cacheable_functions, **_SCAN_CACHEABLE}  # the user's too
            with torch._inductor.config.patch(unsafe_marked_cacheable_functions=marked):
                self._first_calls(u, dev)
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

    def _first_calls(self, u: torch.Tensor, dev: torch.device) -> None:
        """One call of each compiled loop on throwaway copies: where the compiling happens."""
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
                torch.full((self.steps_per_call, self.num_envs), -1, dtype=torch.long, device=dev),
            )

    def _compile_pays(self, seconds: float, episodes: int | None) -> bool:
        """After an eager call of ``seconds``: compile once the eager calls so far have cost as much as compiling
        would (:data:`COMPILE_SECONDS`; the ski-rental rule: never more than twice the better choice's time, without
        knowing how long the run is), unless the calls still to run, at the eager pace so far, would cost less
        eagerly than compiling and running them compiled (:data:`EAGER_SLOWDOWN` times faster). The pace so far
        overstates what is left (a maze's first episodes are its longest), so that second test only holds back a
        compile that cannot pay."""
        self.eager_seconds += seconds
        if self.eager_seconds <= COMPILE_SECONDS:
            return False
        if episodes is None or self.finished == 0:
            return True
        eager_left = self.eager_seconds * max(episodes - self.finished, 0) / self.finished
        return eager_left > COMPILE_SECONDS + eager_left / EAGER_SLOWDOWN
