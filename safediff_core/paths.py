"""The project's folders, from one root: artifacts, shipped models, benchmark results, figures.

The root is, in order: the one given (``--root`` on the command line), the ``SAFEDIFF_ROOT``
environment variable, or the checkout the working directory lies in (the nearest folder up from it
that holds ``pretrained/`` and ``notebooks/``), else the working directory itself. It is never found
from the package's own location, so an installed package (``pip install .``, not ``-e``) finds the
shipped models of the checkout it is run in or pointed at.

Inside ``artifacts/<profile>/`` every generated thing has one place, named here:
``runs/<method>-<fingerprint>`` (training runs), ``eval/<name>`` (evaluations),
``dataset-<fingerprint>`` (datasets of the notebooks).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

ROOT_VARIABLE = "SAFEDIFF_ROOT"


def _checkout_of(folder: Path) -> Path | None:
    for candidate in (folder, *folder.parents):
        if (candidate / "pretrained").is_dir() and (candidate / "notebooks").is_dir():
            return candidate
    return None


def project_root(root: Path | str | None = None) -> Path:
    """The project root: ``root``, else ``$SAFEDIFF_ROOT``, else the working directory's checkout."""
    if root is not None:
        return Path(root).resolve()
    if os.environ.get(ROOT_VARIABLE):
        return Path(os.environ[ROOT_VARIABLE]).resolve()
    cwd = Path.cwd().resolve()
    return _checkout_of(cwd) or cwd


@dataclass(frozen=True)
class ProjectPaths:
    """Every folder of the project below one root."""

    root: Path

    @classmethod
    def find(cls, root: Path | str | None = None) -> ProjectPaths:
        """The paths below :func:`project_root` (``root`` first)."""
        return cls(project_root(root))

    @property
    def artifacts(self) -> Path:
        """What runs make: datasets, training runs, evaluations (ignored by git)."""
        return self.root / "artifacts"

    @property
    def pretrained(self) -> Path:
        """The shipped models (``pretrained/<profile>/<name>/``)."""
        return self.root / "pretrained"

    @property
    def benchmark_results(self) -> Path:
        """Committed measurements (``benchmarks/results/``)."""
        return self.root / "benchmarks" / "results"

    @property
    def figures(self) -> Path:
        """The committed figures and tables ``make reproduce`` rewrites."""
        return self.root / "figures"

    @property
    def notebooks(self) -> Path:
        return self.root / "notebooks"

    @property
    def instructor(self) -> Path:
        """The instructor's notebooks, with the exercises' answers: the sources of ``notebooks/``."""
        return self.root / "instructor"


def profile_dir(artifacts_dir: Path, profile: str) -> Path:
    """``artifacts/<profile>``: everything one profile generates."""
    return Path(artifacts_dir) / profile


def runs_dir(artifacts_dir: Path, profile: str) -> Path:
    """Where a profile's training runs live."""
    return profile_dir(artifacts_dir, profile) / "runs"


def eval_dir(artifacts_dir: Path, profile: str) -> Path:
    """Where a profile's evaluations live (one folder each, ``metrics.json`` and ``traces.parquet``)."""
    return profile_dir(artifacts_dir, profile) / "eval"


def dataset_dir(artifacts_dir: Path, profile: str, name: str) -> Path:
    """A dataset of a profile (``name`` carries its fingerprint)."""
    return profile_dir(artifacts_dir, profile) / name


def relative_to_root(path: Path | str, root: Path | None = None) -> str:
    """``path`` as recorded in a file that travels (a shipped config, a results table): relative to the
    project root where it lies below it (``artifacts/quick/dataset-...``), so the record names no
    machine's checkout; a path outside the root is kept whole, since nothing shorter names it."""
    path = Path(path).resolve()
    base = project_root(root)
    return path.relative_to(base).as_posix() if path.is_relative_to(base) else str(path)
