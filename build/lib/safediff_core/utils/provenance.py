"""Provenance of every figure and table: git commit, profile, seed, wall time, machine."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from datetime import UTC, datetime
from pathlib import Path

from safediff_core import __version__
from safediff_core.utils.atomic import write_json_atomic


def git_commit(repo: Path | None = None) -> str:
    """Current commit hash, ``-dirty`` if tracked source files have changes, ``unknown`` outside git.

    Changes under ``figures/`` do not count: regenerating the figures is what a run is for.
    """
    cwd = repo or Path(__file__).resolve().parents[1]  # the package folder
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(top,exclude)figures"],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def machine_description() -> dict[str, str | int]:
    """The facts about this machine that matter for timings."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count() or 0,
        "python": platform.python_version(),
    }


def write_provenance(path: Path, *, profile: str, seed: int, wall_time_s: float, produced_by: str, **extra) -> Path:
    """Write a provenance JSON next to a figure (atomically) and return its path."""
    record = {
        "produced_by": produced_by,
        "profile": profile,
        "seed": seed,
        "git_commit": git_commit(),
        "safediff_version": __version__,
        "wall_time_s": round(float(wall_time_s), 2),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        **extra,
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_json_atomic(path, record, default=str)


class Stopwatch:
    """Wall time since construction, for provenance records."""

    def __init__(self) -> None:
        self._start = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self._start
