"""One exception per layer; the CLI turns any of them into one line and exit status 1.

Every message names the place (file, column, row) and the bad value, and says how to fix it.
"""

from __future__ import annotations


class ImperceptError(Exception):
    """Base of every error impercept raises on purpose."""


class ParameterError(ImperceptError, ValueError):
    """A parameter value or a config file is wrong."""


class InputError(ImperceptError):
    """A log cannot be read: the message says which file, column and row, and why."""


class EstimationError(ImperceptError):
    """The estimator cannot run on the data it was given (too short, not uniform, ...)."""


class OutputError(ImperceptError):
    """Results cannot be written where they were asked for."""
