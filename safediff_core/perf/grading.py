"""How long a class takes to grade: a synthetic class of students, each handing in every course
notebook (half the instructor's answers, half the students' stubs), graded ``jobs`` exercises at a time."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from safediff_core.exercises.roster import find_submissions, grade_class
from safediff_core.utils.notebook_runner import notebook_paths


def class_grading_time(students: int = 30, jobs: int = 2) -> dict:
    """Grade ``students`` x every course notebook with ``jobs`` at a time; the wall time, the number of
    exercises, and whether the answers earned every point and the stubs none."""
    answers, stubs = notebook_paths(instructor=True), notebook_paths()
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        for i in range(students):
            student = root / f"student{i:02d}"
            student.mkdir()
            for path in answers if i % 2 == 0 else stubs:
                shutil.copy(path, student / path.name)
        submissions, not_graded = find_submissions([root])
        start = time.perf_counter()
        grades = grade_class(submissions, not_graded, jobs=jobs)
        wall = time.perf_counter() - start
    exercises = sum(len(s.rows) for s in grades.students)
    full = [s.score == s.max_score for s in grades.students[::2]]
    none = [s.score == 0 for s in grades.students[1::2]]
    return {
        "students": students,
        "notebooks": len(answers),
        "exercises": exercises,
        "jobs": jobs,
        "wall_s": wall,
        "s_per_exercise": wall / exercises,
        "answers_full_marks": all(full),
        "stubs_zero": all(none),
    }


def grading_markdown(record: dict) -> str:
    """The measurement as the README quotes it."""
    f = record["figures"]
    return (
        "# Grading a class\n\n"
        f"{f['students']} students x {f['notebooks']} notebooks ({f['exercises']} exercises, each in its own "
        f"process), `grade --jobs {f['jobs']}`: **{f['wall_s'] / 60:.1f} min** ({f['s_per_exercise']:.2f} s per "
        f"exercise). Answers earned every point: {f['answers_full_marks']}; stubs none: {f['stubs_zero']}.\n\n"
        f"Machine: {record['machine'].get('cpu', record['machine']['processor'])}, "
        f"{record['machine']['cpu_count']} cores; commit {record['git_commit'][:12]}.\n"
    )
