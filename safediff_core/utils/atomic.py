"""Atomic writes: a temporary name beside the target, then a rename, so a reader (or a run killed
mid-write) never sees half a file. Every output of safediff goes through :func:`atomic_path`, the
small text/JSON files through :func:`write_text_atomic` / :func:`write_json_atomic` on top of it.

The temporary name is ``.<stem>.tmp-<pid><suffix>``: hidden, unique per process (two writers never
share one), and with the target's suffix, since some writers pick the format from it (matplotlib) or
append their own (numpy's ``.npz``).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from safediff_core.errors import SafeDiffError


def temporary_name(path: Path) -> Path:
    """The temporary path :func:`atomic_path` writes ``path`` under."""
    path = Path(path)
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temporary twins of ``path`` (:func:`temporary_name`) whose writing process is gone: a
    job killed before its rename leaves one behind, and its next run clears it. A live writer's is kept."""
    path = Path(path)
    removed = []
    for leftover in path.parent.glob(f".{path.stem}.tmp-*{path.suffix}"):
        pid = leftover.name.removeprefix(f".{path.stem}.tmp-").removesuffix(path.suffix)
        if pid.isdigit() and (int(pid) == os.getpid() or not process_alive(int(pid))):
            _remove(leftover)
            removed.append(leftover)
    return removed


def process_alive(pid: int) -> bool:
    """Whether a process of this id runs on this machine (under any user)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _file_mode() -> int:
    """What a plainly created file gets under the current umask (0644 under the usual 022)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to (a file or a folder); when the block
    finishes it replaces ``path``, when it raises it is removed and ``path`` is left as it was.

    A file gets the permissions of a plainly created one, whatever its writer chose (safetensors
    writes 0600)."""
    path = Path(path)
    tmp = temporary_name(path)
    _remove(tmp)  # a leftover of this very process id, from a run killed before its rename
    try:
        yield tmp
        if tmp.is_file():
            os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def read_json_object(path: Path, error: type[SafeDiffError], advice: str) -> dict:
    """The JSON object in ``path``, or one ``error`` naming the file and ending with ``advice`` when it
    is missing, unreadable, or holds something else than an object."""
    path = Path(path)
    if not path.exists():
        raise error(f"{path} is missing: {advice}")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise error(f"{path} is not valid JSON ({err}): {advice}") from err
    if not isinstance(data, dict):
        raise error(f"{path} holds a {type(data).__name__}, not a JSON object: {advice}")
    return data


def write_json_atomic(path: Path, data, **dumps_options) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically and return the path."""
    return write_text_atomic(path, json.dumps(data, indent=2, **dumps_options))


class OutputFolderError(SafeDiffError):
    """An output folder that cannot be written: found before any work starts."""


MAX_NAME_LENGTH = 200
"""Longest name of a file or folder a command is asked to create: the temporary names beside it add a
few dozen characters to what most file systems allow (255)."""


def check_path_names(path: Path, option: str) -> None:
    """One line naming ``option`` when a part of ``path`` is too long to be created with its temporary twin."""
    long = [part for part in Path(path).parts if len(part) > MAX_NAME_LENGTH]
    if long:
        raise OutputFolderError(
            f"{option}: the name {long[0][:40]}... is {len(long[0])} characters, at most {MAX_NAME_LENGTH}"
        )


def ensure_output_file(path: Path, option: str = "--out") -> Path:
    """Check that a file can be written at ``path`` before the work that produces it (its folder is
    created and probed; a folder at ``path`` itself is refused)."""
    path = Path(path)
    check_path_names(path, option)
    if path.is_dir():
        raise OutputFolderError(f"{option} {path} is a folder: give the path of a file")
    ensure_output_folder(path.parent if str(path.parent) else Path("."), option)
    return path


def ensure_output_folder(folder: Path, option: str = "--out") -> Path:
    """Create ``folder`` if needed and prove it writable (a probe file written and removed), so that a
    long job never runs to its end only to fail at its first write; one line naming the problem."""
    folder = Path(folder)
    check_path_names(folder, option)
    if folder.exists() and not folder.is_dir():
        raise OutputFolderError(f"{option} {folder} is a file, not a folder: choose a folder path")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = temporary_name(folder / "write-probe")
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise OutputFolderError(f"{option} {folder} cannot be written: {err.strerror or err}") from None
    return folder
