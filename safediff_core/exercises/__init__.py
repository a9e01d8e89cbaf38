"""Graded exercises of the course notebooks: a function the student writes, checks that grade it.

An exercise cell of a student notebook holds a stub (``# YOUR CODE HERE``, then
``raise NotImplementedError()``) and ends with :func:`grade`, which prints the points earned check by
check and, where an answer is wrong, what the check found. Each check compares the student's function
with the package's own implementation (or a library's) on hand-made and random inputs; that
reference is switched off while the student's function runs (:mod:`~safediff_core.exercises.guard`),
so a stub cannot pass by calling it. The answers are not in this package: they live in the
instructor's notebooks (``instructor/``), from which the students' (``notebooks/``) are generated
(:mod:`~safediff_core.exercises.student_version`); a teacher grades a class's copies with
``python -m safediff_core grade`` (:mod:`~safediff_core.exercises.submissions`).
"""

from safediff_core.exercises.grader import EXERCISES, CaseResult, Exercise, GradeResult, grade

__all__ = ["EXERCISES", "CaseResult", "Exercise", "GradeResult", "grade"]
