"""Exceptions raised by evride.

Every error a user can cause (bad parameter, malformed file, bad argument) is an
:class:`EvrideError`. The CLI turns it into one line on stderr and exit code 2.
The classes also subclass the matching built-in exception, so ``except ValueError``
keeps working for library users (as python-control does).
"""

from __future__ import annotations

__all__ = ["ConfigError", "DataError", "EvrideError", "ParameterError"]


class EvrideError(Exception):
    """Base class of all errors caused by user input."""


class ParameterError(EvrideError, ValueError):
    """A parameter value is non-physical or outside its allowed range."""


class DataError(EvrideError, ValueError):
    """A data file (drive cycle, road profile) is missing or malformed."""


class ConfigError(EvrideError, ValueError):
    """A TOML configuration file is malformed or names an unknown key."""
