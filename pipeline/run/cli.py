"""Command lines for recipes: generated from the Config dataclass by tyro."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TypeVar

import tyro

from pipeline.run.errors import ConfigError

C = TypeVar("C")


class _ParseError(Exception):
    """Raised from tyro's parse-error hook: the rejected input as one line."""


def _flag(argument) -> str:
    names = getattr(getattr(argument, "lowered", None), "name_or_flags", None)
    return "/".join(names) if names else "an argument"


def _message(event) -> str:
    """One line from tyro's structured parse-error event (no box text is parsed)."""
    kind = type(event).__name__
    if kind == "InvalidChoice":
        return f"{_flag(event.argument)} must be one of {tuple(event.choices)}, got {event.value!r}"
    if kind == "BadValue":
        what = f"got {event.offending_value!r}" if event.offending_value is not None else "too few values"
        return f"{_flag(event.argument)}: {what}"
    if kind == "UnrecognizedArgs":
        return f"unrecognized arguments: {' '.join(event.tokens)} (see --help)"
    if kind == "MissingArgs":
        return f"missing arguments: {', '.join(_flag(a.arg) for a in event.missing_arguments)}"
    if kind == "InstantiationFailure":
        where = f"{_flag(event.argument)}: " if event.argument is not None else ""
        lines = (event.message or "").strip().splitlines()
        return f"{where}{lines[0] if lines else 'invalid value'}"
    return f"could not parse the command line (see {event.prog} --help)"


def _raise(event) -> None:
    raise _ParseError(_message(event))


def _parse(config_cls, argv, default=None):
    """``tyro.cli`` with its parse-error hook (``tyro._errors.on_parse_error``, tyro's own extension point for
    intercepting rejected input; its module is underscore-named, so tyro is pinned exactly) turning a rejection
    into one line; without the hook, tyro's error output is switched off and a generic line is given."""
    hook = getattr(getattr(tyro, "_errors", None), "on_parse_error", None)
    if hook is None:
        try:
            return tyro.cli(config_cls, args=argv, console_outputs=False, default=default)
        except SystemExit as err:
            if err.code not in (0, None):
                raise _ParseError("could not parse the command line (see --help)") from None
            raise
    with hook(_raise):
        return tyro.cli(config_cls, args=argv, default=default)


def flag_value(argv: list[str] | None, *flags: str) -> str | None:
    """The value tyro would take for an option spelled any of ``flags`` (``--env-id`` and ``--env_id``, as
    ``--flag value`` or ``--flag=value``): the last one given, or ``None``. ``argv``: ``sys.argv[1:]`` if ``None``."""
    args = sys.argv[1:] if argv is None else argv
    value = None
    for i, arg in enumerate(args):
        for flag in flags:
            if arg == flag and i + 1 < len(args):
                value = args[i + 1]
            elif arg.startswith(flag + "="):
                value = arg.split("=", 1)[1]
    return value


def flag_values(argv: list[str] | None, *flags: str) -> list[str] | None:
    """The values of a many-valued option spelled any of ``flags`` (``--sizes 15 40``: the tokens up to the next
    option), the last one given, or ``None``. ``argv``: ``sys.argv[1:]`` if ``None``."""
    args = sys.argv[1:] if argv is None else argv
    values = None
    for i, arg in enumerate(args):
        if arg in flags:
            values = []
            for token in args[i + 1 :]:
                if token.startswith("--"):
                    break
                values.append(token)
    return values


def run_cli(
    config_cls: type[C],
    main: Callable[[C], Any],
    argv: list[str] | None = None,
    defaults: Callable[[list[str] | None], C] | None = None,
) -> None:
    """Parse ``argv`` into ``config_cls`` and run ``main``; bad input exits 2 with one line.

    ``defaults(argv)``, if given, is the config the command line starts from (``--help`` shows its values):
    a recipe whose defaults depend on one flag, such as A2C's on ``--env-id``.

    A :class:`ConfigError` (from the config's validation or from a factory) is printed as
    ``error: <message>`` without a traceback, its fields written as this command line's flags; so is tyro's
    own parse error (an unparsable value, an unknown option), built from its structured event instead of its framed box.
    """
    try:
        cfg = _parse(config_cls, argv, defaults(argv) if defaults is not None else None)
    except ConfigError as err:
        print(f"error: {err.as_flags()}", file=sys.stderr)
        raise SystemExit(2) from None
    except _ParseError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    try:
        main(cfg)
    except ConfigError as err:
        print(f"error: {err.as_flags()}", file=sys.stderr)
        raise SystemExit(2) from None
    except KeyboardInterrupt:  # Ctrl-C outside a recipe's own checkpointing loop: one line, not a traceback
        print("interrupted", file=sys.stderr)
        raise SystemExit(130) from None
