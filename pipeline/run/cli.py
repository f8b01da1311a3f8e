"""Command lines for recipes: generated from the Config dataclass by tyro."""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import tyro

from pipeline.run.errors import ConfigError

C = TypeVar("C")


def run_cli(config_cls: type[C], main: Callable[[C], Any], argv: list[str] | None = None) -> None:
    """Parse ``argv`` into ``config_cls`` and run ``main``; bad input exits 2 with one line.

    A :class:`ConfigError` (from the config's validation or from a factory) is printed as
    ``error: <message>`` without a traceback; so is the first line of tyro's own parse error
    (an unparsable value, an unknown option), instead of its framed box.
    """
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            cfg = tyro.cli(config_cls, args=argv)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    except SystemExit as err:
        if err.code not in (0, None):  # tyro's boxed parse error, as one line
            print(f"error: {_first_line(captured.getvalue())}", file=sys.stderr)
            raise SystemExit(2) from None
        sys.stderr.write(captured.getvalue())
        raise
    sys.stderr.write(captured.getvalue())
    try:
        main(cfg)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    except KeyboardInterrupt:  # Ctrl-C outside a recipe's own checkpointing loop: one line, not a traceback
        print("interrupted", file=sys.stderr)
        raise SystemExit(130) from None


def _first_line(text: str) -> str:
    """The message of a tyro error: the first line after its title, frame and rules dropped
    (tyro draws a box on a UTF-8 terminal and a plain title and dashes elsewhere)."""
    lines = [line.strip().strip("│╭╮╰╯─- ").strip() for line in text.splitlines()]
    lines = [line for line in lines if line]
    if len(lines) >= 2:
        return lines[1]
    return lines[0] if lines else "could not parse the command line (see --help)"
