"""One results log for every study: rows in one JSON file, resumable, each stamped with the code that ran it.

A study runs many cells (an evaluation, a training, a fit) that each take minutes, and is stopped and
resumed across sessions. Every study keeps its rows the same way:

* **Resumable.** A row is known by its key (the study's ``key(row)``: what it measured, never how long
  it took); a key already in the log is never run again, so an interrupted study resumes where it stopped.
* **Nothing finished is lost.** The file is rewritten whole under a temporary name and renamed after
  each row (:func:`~safediff_core.utils.atomic.write_json_atomic`), so a kill keeps every finished row.
* **One provenance rule.** :meth:`ResultsLog.entry` takes the commit before the work starts: the code
  that ran the row, whatever is committed while it runs.

The file is a JSON list of objects (the format of every committed study record); a file that is not is
refused in one line naming it, before any work.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Hashable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from safediff_core.errors import ConfigError
from safediff_core.utils.atomic import write_json_atomic
from safediff_core.utils.provenance import git_commit


class ResultsLog:
    """The rows of one study's JSON file (the module docstring)."""

    def __init__(self, path: Path, key: Callable[[Mapping[str, Any]], Hashable]) -> None:
        self.path = Path(path)
        self.key = key
        self.rows: list[dict] = read_rows(self.path)
        self._done = {key(row) for row in self.rows}

    def __contains__(self, key: Hashable) -> bool:
        return key in self._done

    def __len__(self) -> int:
        return len(self.rows)

    def done(self, key: Hashable, **settings: Any) -> bool:
        """Whether ``key`` is logged, measured with ``settings`` (what a rerun may change without changing
        what the cell is: its scenario count, their base seed). A cell logged with other settings is
        refused in one line naming them, rather than reused as if it answered the new question; a row
        that predates a setting reads as that setting's value."""
        if key not in self._done:
            return False
        row = next(r for r in self.rows if self.key(r) == key)
        changed = {name: row[name] for name, value in settings.items() if name in row and row[name] != value}
        if changed:
            asked = ", ".join(f"{name} {settings[name]!r}" for name in changed)
            logged = ", ".join(f"{name} {value!r}" for name, value in changed.items())
            raise ConfigError(
                f"{self.path} holds {key!r} measured with {logged}, not {asked}: choose another results "
                "file, or remove that row to measure it again"
            )
        return True

    @contextmanager
    def entry(self, key: Hashable) -> Iterator[dict]:
        """A new row for ``key``: the block fills the yielded dict; when it ends without an error the row
        is stamped with the commit taken on entry (before the work), appended and written. A row whose
        own key is not ``key`` is refused (a study would otherwise redo or lose it on resume)."""
        if key in self._done:
            raise ValueError(f"{self.path}: {key!r} is logged already; ask `key in log` before the work")
        commit = git_commit()
        row: dict = {}
        yield row
        row["commit"] = commit
        if self.key(row) != key:
            raise ValueError(f"{self.path}: a row logged as {key!r} reads back as {self.key(row)!r}")
        self.rows.append(row)
        self._done.add(key)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.path, self.rows)


def read_rows(path: Path | str) -> list[dict]:
    """The rows of a results log (none where the file is missing); one clear error for a file that is not one."""
    path = Path(path)
    if not path.exists():
        return []
    try:
        rows = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path} is not valid JSON ({err}): restore it from git or choose another file") from err
    if not isinstance(rows, list) or not all(isinstance(row, dict) for row in rows):
        raise ConfigError(f"{path} is not a study's results (a JSON list of rows): choose another file")
    return rows
