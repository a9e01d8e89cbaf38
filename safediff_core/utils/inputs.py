"""Checks of what a user hands over before any work starts: names that become paths, numbers, addresses.

Each raises a :class:`~safediff_core.errors.ConfigError` whose one line names the option and the value,
so the command line answers at once (exit status 2) instead of failing late or deep inside a library.
"""

from __future__ import annotations

import math
import re
import socket
from dataclasses import dataclass
from urllib.parse import urlsplit

from safediff_core.errors import ConfigError

SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}")
"""A name that becomes one folder or file name: letters, digits and ``_ . + -``, at most 100 characters,
not starting with a dot (so never ``..`` nor a hidden file) and without a path separator."""

MAX_EPISODES = 1_000_000
"""The most scenarios one command runs: its scenario list is built first and must fit in memory
(a million scenarios is ~0.2 GB), and more would take weeks on one machine anyway."""


def safe_name(value: str, option: str) -> str:
    """``value`` if it is a :data:`SAFE_NAME`, else one line naming ``option``."""
    if not isinstance(value, str) or not SAFE_NAME.fullmatch(value):
        raise ConfigError(
            f"{option} {value!r} is not a plain name: use letters, digits and _ . + - (at most 100, "
            "not starting with a dot, no path separators)"
        )
    return value


def check_seed(value: int, option: str = "--seed") -> int:
    if not isinstance(value, int) or not 0 <= value < 2**63:
        raise ConfigError(f"{option} must be an integer in [0, 2^63), got {value}")
    return value


def check_count(value: int, option: str, maximum: int = MAX_EPISODES) -> int:
    if not isinstance(value, int) or not 0 < value <= maximum:
        raise ConfigError(f"{option} must be an integer in [1, {maximum:,}], got {value}")
    return value


def check_finite(value: float, option: str, low: float, high: float) -> float:
    """``value`` if it is finite and in ``[low, high]``."""
    if not isinstance(value, int | float) or not math.isfinite(value) or not low <= value <= high:
        raise ConfigError(f"{option} must be a finite number in [{low}, {high}], got {value}")
    return float(value)


@dataclass(frozen=True)
class SchedulerAddress:
    """A Dask scheduler's address, parsed once (``tcp://HOST:PORT``)."""

    host: str
    port: int

    @property
    def url(self) -> str:
        return f"tcp://{self.host}:{self.port}"


def parse_scheduler(address: str, option: str = "--scheduler") -> SchedulerAddress:
    """The one parser of every ``--scheduler``: ``tcp://HOST:PORT``, else one line saying what was given."""
    parts = urlsplit(address)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "tcp" or not parts.hostname or port is None or parts.path not in ("", "/"):
        raise ConfigError(f"{option} {address!r} is not an address of the form tcp://HOST:PORT")
    return SchedulerAddress(parts.hostname, port)


def reach_scheduler(address: str, timeout_s: float = 5.0, option: str = "--scheduler") -> SchedulerAddress:
    """Parse ``address`` and open a TCP connection to it within ``timeout_s``: a scheduler that is not
    there is named in one line within seconds, not after Dask's own retries and a long traceback."""
    parsed = parse_scheduler(address, option)
    try:
        with socket.create_connection((parsed.host, parsed.port), timeout=timeout_s):
            pass
    except OSError as err:
        raise ConfigError(
            f"{option} {address}: no scheduler answers there within {timeout_s:g} s ({err.strerror or err})"
        ) from None
    return parsed
