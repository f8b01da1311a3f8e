"""What the benchmark scripts share: timing a Collector."""

from __future__ import annotations

import time


def collector_frames_per_second(collector, seconds: float) -> float:
    """Frames/s of ``collector`` over ``seconds`` of batches after one warm-up batch; shuts it down."""
    it = iter(collector)
    next(it)
    frames, t = 0, time.perf_counter()
    while time.perf_counter() - t < seconds:
        frames += next(it).numel()
    dt = time.perf_counter() - t
    collector.shutdown()
    return frames / dt
