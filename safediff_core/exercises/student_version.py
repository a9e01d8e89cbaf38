"""The student notebooks (``notebooks/``), generated from the instructor's (``instructor/``).

The instructor's notebook is the source: its exercise cells hold the answer between nbgrader's
``### BEGIN SOLUTION`` / ``### END SOLUTION`` markers (the cell marked ``"nbgrader": {"solution":
true}``), and nbgrader's own preprocessors make the student's copy from it: ``ClearSolutions`` puts
nbgrader's stub (``# YOUR CODE HERE`` / ``raise NotImplementedError()``) where the answer was,
``ClearHiddenTests`` drops anything between ``### BEGIN HIDDEN TESTS`` / ``### END HIDDEN TESTS``. So a
notebook is edited in one place, the answers never reach the importable package, and a course already
on nbgrader can take the instructor sources as they are.
"""

from __future__ import annotations

import json
from pathlib import Path

from safediff_core.paths import ProjectPaths
from safediff_core.utils.atomic import write_text_atomic


def student_notebook(instructor: dict) -> dict:
    """The student's copy of an instructor notebook (JSON as loaded): answers and hidden tests cleared."""
    import nbformat
    from nbgrader.preprocessors import ClearHiddenTests, ClearSolutions

    notebook = nbformat.reads(json.dumps(instructor), as_version=4)  # sources joined into strings
    for preprocessor in (ClearSolutions(), ClearHiddenTests()):
        notebook, _ = preprocessor.preprocess(notebook, {})
    return json.loads(nbformat.writes(notebook))  # and split into lines again, as stored


def notebook_text(notebook: dict) -> str:
    """A notebook as the repository stores it (nbformat's layout: one-space indents, sorted keys)."""
    return json.dumps(notebook, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


def instructor_notebooks(paths: ProjectPaths | None = None) -> list[Path]:
    """The instructor's sequenced notebooks, in order."""
    paths = paths or ProjectPaths.find()
    return sorted(paths.instructor.glob("[0-9][0-9]_*.ipynb"))


def stale_student_notebooks(paths: ProjectPaths | None = None) -> list[str]:
    """Student notebooks that differ from (or lack) what their instructor source generates; empty when
    ``notebooks/`` is up to date."""
    paths = paths or ProjectPaths.find()
    sources = instructor_notebooks(paths)
    stale = []
    for source in sources:
        target = paths.notebooks / source.name
        expected = student_notebook(json.loads(source.read_text()))
        if not target.exists() or json.loads(target.read_text()) != expected:
            stale.append(target.name)
    known = {p.name for p in sources}
    stale += [p.name for p in sorted(paths.notebooks.glob("[0-9][0-9]_*.ipynb")) if p.name not in known]
    return stale


def write_student_notebooks(paths: ProjectPaths | None = None) -> list[Path]:
    """Regenerate every student notebook from its instructor source; returns those rewritten."""
    paths = paths or ProjectPaths.find()
    written = []
    for source in instructor_notebooks(paths):
        target = paths.notebooks / source.name
        text = notebook_text(student_notebook(json.loads(source.read_text())))
        if not target.exists() or target.read_text() != text:
            write_text_atomic(target, text)
            written.append(target)
    return written
