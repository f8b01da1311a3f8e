"""Progress bars for long work: tqdm on a terminal, silent in logs and tests."""

from __future__ import annotations

import sys

from tqdm import tqdm


def progress(
    iterable=None, *, total: int | None = None, desc: str = "", unit: str = "it", enabled: bool = True, **kwargs
) -> tqdm:
    """A tqdm bar on stderr, shown only when ``enabled`` and stderr is a terminal."""
    return tqdm(
        iterable,
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=0.5,
        disable=not enabled or not sys.stderr.isatty(),
        **kwargs,
    )
