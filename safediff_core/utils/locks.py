"""One writer per folder: a lock file holding the owner's process id.

Two ``generate`` runs on one dataset, or two trainings into one run folder, would interleave their
writes (and a starting ``generate`` removes the temporary shards it finds, which another live run may
be writing). The lock makes the second one stop at once with one line. A lock whose process is gone
(a run killed with ``kill -9``) is stale and taken over, so a killed run can always be resumed.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from pathlib import Path

from safediff_core.errors import SafeDiffError
from safediff_core.utils.atomic import process_alive

LOCK_NAME = ".safediff.lock"


class FolderInUseError(SafeDiffError):
    """Another live process holds the folder's lock."""


def _holder(path: Path) -> tuple[str, int] | None:
    """(host, pid) written in a lock file, or None if it is unreadable or half-written."""
    try:
        host, pid = path.read_text().split()
        return host, int(pid)
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def folder_lock(folder: Path, what: str) -> Iterator[Path]:
    """Hold ``folder``'s lock while the block runs (``what`` names the job in the refusal)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    me = f"{socket.gethostname()} {os.getpid()}"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is not None and (holder[0] != socket.gethostname() or process_alive(holder[1])):
                raise FolderInUseError(
                    f"{folder} is in use by process {holder[1]} on {holder[0]} ({what}): wait for it to finish, "
                    f"or delete {path} if that process is gone"
                ) from None
            path.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as f:
            f.write(me)
        break
    else:
        raise FolderInUseError(f"{folder}: could not take its lock {path}")
    try:
        yield path
    finally:
        if _holder(path) == (socket.gethostname(), os.getpid()):
            path.unlink(missing_ok=True)
