"""Provenance of every figure and table: git commit, profile, seed, wall time, machine."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from datetime import UTC, datetime
from pathlib import Path

from safediff_core import __version__
from safediff_core.errors import ConfigError
from safediff_core.utils.atomic import write_json_atomic


def _git(args: list[str], repo: Path | None) -> str | None:
    """``git args`` run in ``repo`` (default: the package folder), its output stripped; ``None`` outside git."""
    cwd = repo or Path(__file__).resolve().parents[1]
    try:
        return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def git_commit(repo: Path | None = None) -> str:
    """Current commit hash, ``-dirty`` if tracked source files have changes, ``unknown`` outside git.

    Changes under ``figures/`` do not count: regenerating the figures is what a run is for.
    """
    commit = _git(["rev-parse", "HEAD"], repo)
    dirty = _git(["status", "--porcelain", "--untracked-files=no", "--", ".", ":(top,exclude)figures"], repo)
    if commit is None or dirty is None:
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def last_change(commit: str, path: str, repo: Path | None = None) -> str | None:
    """The short hash of the last commit at or before ``commit`` that changed ``path`` (``None`` where
    git or the history cannot tell): which version of a committed folder, the shipped models say, a
    row stamped with ``commit`` ran with."""
    return _git(["log", "-1", "--format=%h", commit.removesuffix("-dirty"), "--", f":(top){path}"], repo) or None


VECTOR_EXTENSIONS = ("avx512f", "avx2", "asimd")
"""CPU flags, widest first, of the vector units torch's CPU kernels choose between."""


def cpu_description(cpuinfo: Path = Path("/proc/cpuinfo")) -> str | None:
    """The CPU's model, family and widest vector extension (``AMD EPYC, family 26 model 2, avx512f``),
    from ``cpuinfo``; ``None`` where there is none (not Linux).

    It matters for results, not only timings: torch picks its kernels by the vector unit, and a
    diffusion model trained with AVX-512 kernels differs in its last bits from one trained with AVX2,
    which the closed loop amplifies into other episodes (the reference planners, whose physics
    uses neither, stay bit-identical)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return None
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            if fields:
                break  # the first processor's block is enough
            continue
        fields.setdefault(key.strip(), value.strip())
    flags = set(fields.get("flags", fields.get("Features", "")).split())
    parts = [fields.get("model name", platform.machine())]
    if "cpu family" in fields:
        parts.append(f"family {fields['cpu family']} model {fields.get('model', '?')}")
    parts.append(next((flag for flag in VECTOR_EXTENSIONS if flag in flags), "no vector extension named"))
    return ", ".join(parts)


def machine_description() -> dict[str, str | int]:
    """The facts about this machine that matter for timings, and the CPU, which matters for the last
    bits of a trained model (:func:`cpu_description`)."""
    description: dict[str, str | int] = {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count() or 0,
        "python": platform.python_version(),
    }
    cpu = cpu_description()
    if cpu is not None:
        description["cpu"] = cpu
    return description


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


def declare(path: Path, declaration: dict, refusal: str) -> dict:
    """Write ``declaration`` to ``path`` with the commit and the time, before the run it declares, so that
    what the run measures cannot be chosen after seeing it. A declaration already at ``path`` is kept
    when it declares the same and refused with ``refusal`` when it does not."""
    path = Path(path)
    if path.exists():
        stored = json.loads(path.read_text())
        if {key: stored.get(key) for key in declaration} != json.loads(json.dumps(declaration)):
            raise ConfigError(f"{path} {refusal}")
        return stored
    record = declaration | {"commit": git_commit(), "declared_utc": datetime.now(UTC).isoformat(timespec="seconds")}
    write_json_atomic(path, record)
    return record
