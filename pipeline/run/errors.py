"""The one error type for bad user input."""

from __future__ import annotations

import re


class ConfigError(ValueError):
    """A value given by the user is not allowed; the message names it and the rule.

    ``fields`` are the config fields the message names (by their Python names, as a notebook user writes them);
    a recipe's command line shows them as its flags (:meth:`as_flags`), prints one line and exits with status 2.

    >>> err = ConfigError("num_envs must be >= 1, got 0", "num_envs")
    >>> str(err)
    'num_envs must be >= 1, got 0'
    >>> err.as_flags()
    '--num-envs must be >= 1, got 0'
    """

    def __init__(self, message: str, *fields: str) -> None:
        super().__init__(message)
        self.fields = fields

    def as_flags(self) -> str:
        """The message with each of its fields written as the command-line flag that sets it."""
        message = str(self)
        for field in self.fields:
            message = re.sub(rf"(?<![\w-]){re.escape(field)}(?![\w-])", "--" + field.replace("_", "-"), message)
        return message
