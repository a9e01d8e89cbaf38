"""The project's error types. A :class:`SafeDiffError` is a user error (a bad argument, a missing or
corrupt file, a folder that holds something else): the command line prints its message in one line
and exits with status 2. Anything else is a bug and keeps its traceback."""

from __future__ import annotations


class SafeDiffError(Exception):
    """A problem with what the user asked for or gave; the message names it and says what to do."""


class ConfigError(SafeDiffError, ValueError):
    """An invalid setting or name (a ``ValueError`` too, as Python's convention for bad arguments)."""


class ClusterLost(SafeDiffError):
    """The Dask scheduler a sweep ran on went away before the sweep finished; what finished is written."""
