"""Grading students' notebooks: each file's exercise cells run alone, in a process of their own, and
are scored check by check (:func:`~safediff_core.exercises.grader.grade`).

Only the exercise cell runs, not the notebook: an exercise is a function written from the maths above
it, so its cell imports what it needs (a test holds every instructor cell to that), and grading a
class takes minutes, not the hours whole notebooks take at ``quick``. The cell runs without its
``grade(...)`` call, with the exercise's references disabled for the whole cell, in a child process
with a time limit whose grade only the grader can report (:mod:`~safediff_core.exercises.sandbox`), so
a student's endless loop, crash or forged output costs that exercise only. A file that is not a
notebook scores zero on its exercises, with the reason, and the rest of the class is graded
(:mod:`~safediff_core.exercises.roster` makes the class: students, missing notebooks, totals).
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.exercises.grader import EXERCISES, GradeResult, copied_message, grade, zero
from safediff_core.exercises.guard import copied_references, references_disabled

GRADE_CALL = re.compile(r"""\bgrade\(\s*["'](\d\d\.\w+)["']""")
"""A cell's ``grade("NN.name", ...)`` call names its exercise."""

TIMEOUT_S = 120.0
"""Seconds one exercise cell may run (its checks included) before it scores 0."""


def exercise_cells(notebook: dict) -> dict[str, str]:
    """Exercise key -> source of the code cell that grades it (found by its ``grade("NN.name", ...)``)."""
    found: dict[str, str] = {}
    for cell in notebook.get("cells", []):
        source = "".join(cell.get("source", ""))
        if cell.get("cell_type") == "code":
            for key in GRADE_CALL.findall(source):
                if key in EXERCISES:
                    found.setdefault(key, source)
    return found


COURSE_NUMBER = re.compile(r"(?:^|[^0-9])(\d\d)_[A-Za-z]")
"""A course notebook's number in a file name: ``00_overview.ipynb``, or after a prefix, ``ada_00_overview.ipynb``."""


def course_number(name: str) -> str | None:
    """The two-digit course number of the file name ``name``, or ``None``."""
    match = COURSE_NUMBER.search(name)
    return match.group(1) if match else None


def expected_exercises(path: Path, cells: dict[str, str]) -> list[str]:
    """The exercises a file is graded on: those of the course notebook its name is numbered by
    (:func:`course_number`), and any other whose cell it holds."""
    number = course_number(Path(path).name)
    keys = [key for key in EXERCISES if number is not None and key.startswith(number + ".")]
    keys += [key for key in cells if key not in keys]
    if not keys:
        raise ConfigError(f"{path}: no exercise cell and no course notebook number (NN_...) in its name")
    return keys


def without_grade_calls(source: str) -> str:
    """The cell's code minus its top-level statements that call ``grade``: the function is defined,
    nothing is graded yet (the grader calls it under its own guard)."""
    tree = ast.parse(source)
    kept = [
        node
        for node in tree.body
        if not any(
            isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "grade" for n in ast.walk(node)
        )
    ]
    return ast.unparse(ast.Module(body=kept, type_ignores=[]))


def grade_cell(key: str, source: str) -> GradeResult:
    """Run an exercise cell's code (without its ``grade`` call, the exercise's references disabled for
    the whole cell) and grade the function it defines; a cell whose functions carry a reference's code
    scores 0."""
    exercise = EXERCISES[key]
    try:
        code = without_grade_calls(source)
    except SyntaxError as err:
        return zero(key, f"The cell does not parse: {err.msg} (line {err.lineno}).")
    namespace: dict = {"__name__": "__exercise__"}
    try:
        with references_disabled(exercise.references):
            exec(compile(code, f"<{key} cell>", "exec"), namespace)  # noqa: S102 - grading runs the student's code
    except Exception as err:  # noqa: BLE001 - name whatever the student's cell raised
        return zero(key, f"The cell raised {type(err).__name__} before grading: {err}")
    function = namespace.get(exercise.function)
    if not callable(function):
        return zero(key, f"The cell defines no function named {exercise.function}.")
    copies = copied_references(namespace.values(), exercise.references)
    if copies:
        return zero(key, copied_message(copies))
    return grade(key, function, verbose=False)


def read_notebook(path: Path) -> dict:
    """The notebook at ``path`` as JSON; a :class:`ConfigError` naming the file when it is not one."""
    try:
        notebook = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"{path}: not a readable notebook ({err})") from err
    if not isinstance(notebook, dict) or not isinstance(notebook.get("cells", []), list):
        raise ConfigError(f"{path}: not a notebook (no list of cells)")
    return notebook


def submission_tasks(path: Path) -> list[tuple[str, str, str | GradeResult]]:
    """What grading one student file takes: per exercise it is graded on, its status (``graded``, or
    ``unreadable`` when the file is not a notebook) and the cell's source to run, or the result already
    known (a missing cell, an unreadable file: zero and why)."""
    path = Path(path)
    try:
        cells = exercise_cells(read_notebook(path))
    except ConfigError as err:
        return [
            (key, "unreadable", zero(key, f"The file is not a readable notebook: {err}"))
            for key in expected_exercises(path, {})
        ]
    tasks: list[tuple[str, str, str | GradeResult]] = []
    for key in expected_exercises(path, cells):
        missing = zero(key, f"No cell calls grade({key!r}, ...): the exercise cell is missing.")
        tasks.append((key, "graded", cells.get(key, missing)))
    return tasks
