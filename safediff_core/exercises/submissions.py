"""Grading students' notebooks: each file's exercise cells run alone, in a process of their own, and
are scored check by check (:func:`~safediff_core.exercises.grader.grade`).

Only the exercise cell runs, not the notebook: an exercise is a function written from the maths above
it, so its cell imports what it needs (a test holds every instructor cell to that), and grading a
class takes seconds, not the minutes to hours a whole notebook takes at ``quick``. The cell runs
without its ``grade(...)`` call, in a child process with a time limit, so a student's endless loop or
crash costs that exercise only. The report is one row per student file and exercise, partial credit
per check, and Gradescope's results format per file (``score``, ``tests`` with ``max_score``).
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.exercises.grader import EXERCISES, CaseResult, GradeResult, grade
from safediff_core.utils.atomic import write_json_atomic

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


def expected_exercises(path: Path, cells: dict[str, str]) -> list[str]:
    """The exercises a file is graded on: those of the course notebook its name starts with (``00_...``),
    and any other whose cell it holds."""
    number = path.name[:2]
    keys = [key for key in EXERCISES if key.startswith(number + ".") and path.name[2:3] == "_"]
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
    """Run an exercise cell's code (without its ``grade`` call) and grade the function it defines."""
    exercise = EXERCISES[key]
    try:
        code = without_grade_calls(source)
    except SyntaxError as err:
        return _zero(key, f"The cell does not parse: {err.msg} (line {err.lineno}).")
    namespace: dict = {"__name__": "__exercise__"}
    try:
        exec(compile(code, f"<{key} cell>", "exec"), namespace)  # noqa: S102 - grading runs the student's code
    except Exception as err:  # noqa: BLE001 - name whatever the student's cell raised
        return _zero(key, f"The cell raised {type(err).__name__} before grading: {err}")
    function = namespace.get(exercise.function)
    if not callable(function):
        return _zero(key, f"The cell defines no function named {exercise.function}.")
    return grade(key, function, verbose=False)


def _zero(key: str, message: str) -> GradeResult:
    return GradeResult(key, 0.0, EXERCISES[key].points, message)


@dataclass(frozen=True)
class SubmissionGrade:
    """One student file: each exercise's result."""

    file: str
    results: tuple[GradeResult, ...]

    @property
    def score(self) -> float:
        return sum(r.earned for r in self.results)

    @property
    def max_score(self) -> int:
        return sum(r.points for r in self.results)

    def gradescope(self) -> dict:
        """Gradescope's autograder results (``score``, one test per check with ``max_score``), plus our
        file and per-exercise rows."""
        tests = []
        for result in self.results:
            cases = result.cases or (CaseResult("the exercise", 0.0, result.points, result.message),)
            for case in cases:
                earned = 0.0 if result.earned == 0 else case.earned  # a reference call voids every check
                output = result.message if result.earned == 0 and result.message else case.message
                tests.append(
                    {"name": f"{result.key}: {case.what}", "score": earned, "max_score": case.points, "output": output}
                )
        return {
            "file": self.file,
            "score": self.score,
            "max_score": self.max_score,
            "exercises": [
                {"key": r.key, "score": r.earned, "max_score": r.points, "message": r.message} for r in self.results
            ],
            "tests": tests,
        }


def grade_submission(path: Path, isolate: bool = True, timeout_s: float = TIMEOUT_S) -> SubmissionGrade:
    """Grade one student's notebook: every exercise it is graded on, a missing cell scoring 0.

    ``isolate``: each exercise in a child process with ``timeout_s`` (the command line); ``False`` runs
    them here (the tests, on trusted cells)."""
    path = Path(path)
    try:
        notebook = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError(f"{path}: not a readable notebook ({err})") from err
    cells = exercise_cells(notebook)
    results = []
    for key in expected_exercises(path, cells):
        if key not in cells:
            results.append(_zero(key, f"No cell calls grade({key!r}, ...): the exercise cell is missing."))
        elif isolate:
            results.append(_grade_in_child(key, cells[key], timeout_s))
        else:
            results.append(grade_cell(key, cells[key]))
    return SubmissionGrade(str(path), tuple(results))


def _grade_in_child(key: str, source: str, timeout_s: float) -> GradeResult:
    try:
        done = subprocess.run(
            [sys.executable, "-m", "safediff_core.exercises.submissions"],
            input=json.dumps({"key": key, "source": source}),
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return _zero(key, f"The cell ran past {timeout_s:g} s (an endless loop?).")
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return _zero(key, f"The cell's process ended with status {done.returncode}: {tail}")
    row = json.loads(lines[-1])
    cases = tuple(CaseResult(**case) for case in row.pop("cases"))
    return GradeResult(**row, cases=cases)


def grade_table(grades: list[SubmissionGrade]):
    """Points per file (rows) and exercise (columns), with each file's total."""
    import pandas as pd

    rows = {g.file: {r.key: r.earned for r in g.results} | {"total": g.score, "of": g.max_score} for g in grades}
    return pd.DataFrame.from_dict(rows, orient="index")


def write_report(grades: list[SubmissionGrade], out: Path) -> Path:
    """The class's results as JSON, one entry per student file (:meth:`SubmissionGrade.gradescope`)."""
    return write_json_atomic(Path(out), [g.gradescope() for g in grades])


def _main() -> None:
    """Child process: read ``{"key", "source"}`` on stdin, print the result as one JSON line."""
    request = json.loads(sys.stdin.read())
    result = grade_cell(request["key"], request["source"])
    print(json.dumps(asdict(result)))


if __name__ == "__main__":
    _main()
