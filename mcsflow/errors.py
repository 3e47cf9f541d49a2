"""User-facing errors.

Every error a user can cause (bad config, bad file, bad CLI value) is raised as a subclass of
:class:`McsflowError` whose message is one line naming the key or file and what is wrong. The CLI
prints that line and exits with code 2; it never shows a traceback for these.
"""

from __future__ import annotations


class McsflowError(Exception):
    """Base class for errors caused by user input; ``str(err)`` is a one-line message."""


class ConfigError(McsflowError, ValueError):
    """A study file or configuration value is invalid (message: ``key.path: reason``)."""


class InputFileError(McsflowError, ValueError):
    """An input file (PSD table, packing, store) is missing or malformed."""


class NotBuiltError(McsflowError):
    """A command or feature that is planned but not implemented yet."""


class RunError(McsflowError, RuntimeError):
    """A simulation or analysis cannot proceed (unstable step, I/O failure, ...)."""
