"""A class graded at once: who handed in what, what is missing, each student's total, and the exports.

A **student** is a folder of the class folder (``class/alice/00_overview.ipynb`` is alice's), or, for a
flat folder, what a pattern's named group ``student`` matches in each file's path (``--student-pattern
'(?P<student>[a-z]+)_\\d\\d'`` reads ``alice_00_overview.ipynb``). A **notebook** is known by the course
number in its file name (``00_overview``, ``ada_00_overview``). Every student is expected to hand in every notebook that
anyone in the class handed in (or the ones named): one that is absent gives a zero row per exercise,
marked ``missing``. Exercises are graded in parallel (``jobs`` children at a time, each exercise in a
process of its own), and nothing one submission does stops the others: an unreadable file is a row of
zeros with its reason, a file that is no course notebook is listed as not graded.

The exports: ``grades.csv`` (one row per student and exercise: file, status, points and the reason),
``totals.csv`` (one row per student), ``gradescope/<student>.json`` (Gradescope's autograder results for
that student: ``score``, one test per check with ``max_score``) and ``report.json`` (all of it).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from safediff_core.errors import ConfigError
from safediff_core.exercises.grader import EXERCISES, CaseResult, GradeResult, zero
from safediff_core.exercises.sandbox import grade_in_child
from safediff_core.exercises.submissions import TIMEOUT_S, course_number, grade_cell, submission_tasks
from safediff_core.utils.atomic import write_json_atomic, write_text_atomic


@dataclass(frozen=True)
class Submission:
    """One notebook a student handed in (``path``), or did not (``path`` is ``None``)."""

    student: str
    notebook: str
    """The course number (``00``), or the file's stem when its name has none."""
    path: Path | None


@dataclass(frozen=True)
class ExerciseRow:
    """One exercise of one student: where it came from and its grade."""

    student: str
    notebook: str
    file: str
    status: str
    """``graded``, ``missing`` (the notebook was not handed in) or ``unreadable``."""
    result: GradeResult


@dataclass(frozen=True)
class StudentGrade:
    """Every exercise row of one student."""

    student: str
    rows: tuple[ExerciseRow, ...]

    @property
    def score(self) -> float:
        return sum(r.result.earned for r in self.rows)

    @property
    def max_score(self) -> int:
        return sum(r.result.points for r in self.rows)

    def gradescope(self) -> dict:
        """Gradescope's autograder results for this student: one test per check (a reference called or
        copied voids every check of its exercise), plus our per-exercise rows."""
        tests = []
        for row in self.rows:
            result = row.result
            cases = result.cases or (CaseResult("the exercise", 0.0, result.points, result.message),)
            for case in cases:
                earned = 0.0 if result.earned == 0 else case.earned
                output = result.message if result.earned == 0 and result.message else case.message
                name = f"{result.key}: {case.what}"
                tests.append({"name": name, "score": earned, "max_score": case.points, "output": output})
        exercises = [
            {"key": r.result.key, "file": r.file, "status": r.status, "score": r.result.earned,
             "max_score": r.result.points, "message": r.result.message}
            for r in self.rows
        ]  # fmt: skip
        return {"student": self.student, "score": self.score, "max_score": self.max_score, "exercises": exercises,
                "tests": tests}  # fmt: skip


@dataclass(frozen=True)
class ClassGrades:
    """A class's grades: one :class:`StudentGrade` per student, and the files not graded (and why)."""

    students: tuple[StudentGrade, ...]
    not_graded: tuple[tuple[str, str], ...] = ()

    def table(self):
        """Points per student (rows) and exercise (columns), with each student's total."""
        import pandas as pd

        rows = {
            s.student: {r.result.key: r.result.earned for r in s.rows} | {"total": s.score, "of": s.max_score}
            for s in self.students
        }
        return pd.DataFrame.from_dict(rows, orient="index")

    def write(self, out: Path) -> Path:
        """Write the exports of the module docstring into the folder ``out``; returns it."""
        out = Path(out)
        (out / "gradescope").mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "grades.csv", _csv(
            ["student", "notebook", "file", "exercise", "status", "earned", "points", "message"],
            [[r.student, r.notebook, r.file, r.result.key, r.status, f"{r.result.earned:g}", r.result.points,
              r.result.message] for s in self.students for r in s.rows],
        ))  # fmt: skip
        write_text_atomic(
            out / "totals.csv",
            _csv(["student", "total", "of"], [[s.student, f"{s.score:g}", s.max_score] for s in self.students]),
        )
        for student in self.students:
            write_json_atomic(out / "gradescope" / f"{file_name(student.student)}.json", student.gradescope())
        report = {"students": [s.gradescope() for s in self.students]}
        report["not_graded"] = [{"file": f, "reason": why} for f, why in self.not_graded]
        write_json_atomic(out / "report.json", report)
        return out


def _csv(header: list[str], rows: list[list]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def file_name(student: str) -> str:
    """``student`` as a plain file name: letters, digits, ``.``, ``_`` and ``-``, everything else ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", student).lstrip(".") or "_"


def find_submissions(
    roots: list[Path], student_pattern: str | None = None, notebooks: list[str] | None = None
) -> tuple[list[Submission], list[tuple[str, str]]]:
    """Every notebook under ``roots`` (files, or folders searched below) as a :class:`Submission`, plus
    one missing per student and expected notebook (``notebooks``, else every one handed in by anyone);
    and the files that are no course notebook, each with the reason. Refuses, before any grading, a
    root that does not exist, a pattern without a ``student`` group, or a file the pattern misses."""
    pattern = _student_pattern(student_pattern)
    found: list[Submission] = []
    for root in roots:
        root = Path(root)
        if root.is_file():
            files, base = [root], root.parent
        elif root.is_dir():
            files = sorted(p for p in root.rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
            base = root
        else:
            raise ConfigError(f"{root}: no such notebook or folder")
        for path in files:
            found.append(Submission(_student_of(path, base, root, pattern), _notebook_of(path), path))
    if not found:
        raise ConfigError(f"no notebooks under {', '.join(map(str, roots))}")
    course = [s for s in found if course_number(s.path.name) is not None]
    graded = [s for s in found if course_number(s.path.name) is not None or _holds_exercise(s.path)]
    reason = "its name has no course number (NN_...) and it holds no exercise cell"
    not_graded = [(str(s.path), reason) for s in found if s not in graded]
    expected = sorted(set(notebooks) if notebooks else {s.notebook for s in course})
    unknown = [n for n in expected if not any(k.startswith(n + ".") for k in EXERCISES)]
    if unknown:
        raise ConfigError(f"no course notebook numbered {', '.join(unknown)}: the graded ones are 00-08")
    students = sorted({s.student for s in found})
    handed = {(s.student, s.notebook) for s in graded}
    missing = [Submission(st, n, None) for st in students for n in expected if (st, n) not in handed]
    return sorted(graded + missing, key=lambda s: (s.student, s.notebook, str(s.path))), not_graded


def _student_pattern(text: str | None) -> re.Pattern | None:
    if text is None:
        return None
    try:
        pattern = re.compile(text)
    except re.error as err:
        raise ConfigError(f"--student-pattern {text!r} is not a regular expression: {err}") from err
    if "student" not in pattern.groupindex:
        raise ConfigError(f"--student-pattern {text!r} needs a named group (?P<student>...)")
    return pattern


def _student_of(path: Path, base: Path, root: Path, pattern: re.Pattern | None) -> str:
    if pattern is not None:
        match = pattern.search(path.relative_to(base).as_posix())
        if match is None or not match.group("student"):
            raise ConfigError(f"{path}: --student-pattern {pattern.pattern!r} finds no student in its path")
        return match.group("student")
    parts = path.relative_to(base).parts
    return parts[0] if len(parts) > 1 else (root.resolve().name if root.is_dir() else path.resolve().parent.name)


def _notebook_of(path: Path) -> str:
    return course_number(path.name) or path.stem


def _holds_exercise(path: Path) -> bool:
    try:
        return bool(submission_tasks(path))
    except ConfigError:
        return False


def grade_class(
    submissions: list[Submission],
    not_graded: list[tuple[str, str]] = (),
    jobs: int = 1,
    timeout_s: float = TIMEOUT_S,
    grade: Callable[[str, str, float], GradeResult] = grade_in_child,
    progress: bool = True,
) -> ClassGrades:
    """Grade every submission, ``jobs`` exercises at a time (each in its own child process: ``grade``),
    and group the rows by student."""
    from tqdm.auto import tqdm

    if jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {jobs}")
    planned: list[tuple[Submission, str, str, str | GradeResult]] = []
    for sub in submissions:
        if sub.path is None:
            for key in (k for k in EXERCISES if k.startswith(sub.notebook + ".")):
                planned.append((sub, key, "missing", zero(key, f"Notebook {sub.notebook} was not handed in.")))
            continue
        planned += [(sub, key, status, task) for key, status, task in submission_tasks(sub.path)]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [
            None if isinstance(task, GradeResult) else pool.submit(grade, key, task, timeout_s)
            for _, key, _, task in planned
        ]
        results = []
        for (_, _, _, task), future in tqdm(
            list(zip(planned, futures, strict=True)), desc="grading", unit="exercise", disable=not progress
        ):
            results.append(task if future is None else future.result())
    by_student: dict[str, list[ExerciseRow]] = {}
    for (sub, _, status, _), result in zip(planned, results, strict=True):
        file = str(sub.path) if sub.path is not None else "missing"
        by_student.setdefault(sub.student, []).append(ExerciseRow(sub.student, sub.notebook, file, status, result))
    students = tuple(StudentGrade(name, tuple(rows)) for name, rows in sorted(by_student.items()))
    return ClassGrades(students, tuple(not_graded))


def grade_submission(path: Path, isolate: bool = True, timeout_s: float = TIMEOUT_S) -> list[GradeResult]:
    """Grade one student's notebook: every exercise it is graded on, a missing cell or an unreadable
    file scoring 0 with its reason.

    ``isolate``: each exercise in a child process with ``timeout_s`` (the command line); ``False`` runs
    them here (the tests, on trusted cells)."""
    results = []
    for key, _, task in submission_tasks(path):
        if isinstance(task, GradeResult):
            results.append(task)
        else:
            results.append(grade_in_child(key, task, timeout_s) if isolate else grade_cell(key, task))
    return results
