"""Run the course notebooks with papermill, in order, at a profile.

``make reproduce`` calls this at ``quick`` on the instructor's notebooks (``instructor/``, the
exercises answered): executed copies go to ``artifacts/<profile>/executed/`` and figures to
``figures/``; every model is trained from scratch (``use_pretrained=False``), and the command line
then ships the trained runs (``shipping.refresh_pretrained``). The tests call :func:`run_notebook` at
``smoke`` on the students' notebooks (``notebooks/``, generated from the instructor's by
:mod:`safediff_core.exercises.student_version`, the stubs scoring 0) with a temporary figures
directory, so a test run never overwrites the committed figures.
"""

from __future__ import annotations

import time
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.paths import ProjectPaths, profile_dir


def notebook_paths(paths: ProjectPaths | None = None, instructor: bool = False) -> list[Path]:
    """The sequenced notebooks (``NN_name.ipynb``) of the project at ``paths`` (default: the found
    root), in order: the students' (``notebooks/``), or with ``instructor`` their sources."""
    paths = paths or ProjectPaths.find()
    folder = paths.instructor if instructor else paths.notebooks
    found = sorted(p for p in folder.glob("[0-9][0-9]_*.ipynb"))
    if not found:
        raise ConfigError(f"no notebooks under {folder}: run from the checkout or pass --root / SAFEDIFF_ROOT")
    return found


def run_notebook(
    path: Path,
    *,
    profile: str,
    seed: int,
    figures_dir: Path,
    artifacts_dir: Path,
    executed_dir: Path,
    use_pretrained: bool | None = None,
    progress: bool = True,
) -> Path:
    """Execute one notebook with papermill and return the path of the executed copy.

    ``use_pretrained``: passed to the notebooks whose parameters cell has it; ``None`` keeps their
    default (the shipped models)."""
    import papermill as pm

    executed_dir.mkdir(parents=True, exist_ok=True)
    out = executed_dir / path.name
    parameters = {
        "profile": profile,
        "seed": seed,
        "figures_dir": str(figures_dir),
        "artifacts_dir": str(artifacts_dir),
    }
    if use_pretrained is not None and "use_pretrained" in pm.inspect_notebook(str(path)):
        parameters["use_pretrained"] = use_pretrained
    pm.execute_notebook(
        str(path),
        str(out),
        parameters=parameters,
        cwd=str(path.parent),
        kernel_name="python3",
        progress_bar=progress,
    )
    return out


def select_notebooks(
    only: list[str] | None = None, paths: ProjectPaths | None = None, instructor: bool = False
) -> list[Path]:
    """The sequenced notebooks (:func:`notebook_paths`), or those whose two-digit number is in ``only``
    (in order).

    A long ``make reproduce`` can then run in parts (``--only 00 01 02``, later ``--only 03 ...``):
    the runs and evaluations of earlier notebooks are reused by fingerprint.
    """
    notebooks = notebook_paths(paths, instructor)
    if only is None:
        return notebooks
    numbers = {p.name[:2] for p in notebooks}
    unknown = sorted(set(only) - numbers)
    if unknown:
        raise ConfigError(f"no notebook numbered {', '.join(unknown)}: choose from {', '.join(sorted(numbers))}")
    return [p for p in notebooks if p.name[:2] in only]


def run_all(
    profile: str,
    seed: int = 0,
    figures_dir: Path | None = None,
    only: list[str] | None = None,
    paths: ProjectPaths | None = None,
) -> list[tuple[str, float]]:
    """Run every instructor notebook (or those of ``only``) of the project at ``paths`` in order, each
    training its models instead of using the shipped ones; returns (name, seconds) per notebook."""
    paths = paths or ProjectPaths.find()
    artifacts = paths.artifacts
    figures = figures_dir or paths.figures
    timings = []
    for path in select_notebooks(only, paths, instructor=True):
        start = time.perf_counter()
        run_notebook(
            path,
            profile=profile,
            seed=seed,
            figures_dir=figures,
            artifacts_dir=artifacts,
            executed_dir=profile_dir(artifacts, profile) / "executed",
            use_pretrained=False,
        )
        timings.append((path.name, time.perf_counter() - start))
        print(f"{path.name}: {timings[-1][1]:.1f} s")
    return timings
