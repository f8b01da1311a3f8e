"""The one error type for bad user input."""


class ConfigError(ValueError):
    """A value given by the user is not allowed; the message names it and the rule.

    Recipes' command lines turn it into one line on stderr and exit status 2.
    """
