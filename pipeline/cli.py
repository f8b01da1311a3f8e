"""Command lines for recipes: generated from the Config dataclass by tyro."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TypeVar

import tyro

from pipeline.errors import ConfigError

C = TypeVar("C")


def run_cli(config_cls: type[C], main: Callable[[C], Any], argv: list[str] | None = None) -> None:
    """Parse ``argv`` into ``config_cls`` and run ``main``; bad input exits 2 with one line.

    A :class:`ConfigError` (from the config's validation or from a factory) is printed as
    ``error: <message>`` without a traceback.
    """
    try:
        cfg = tyro.cli(config_cls, args=argv)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    try:
        main(cfg)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
