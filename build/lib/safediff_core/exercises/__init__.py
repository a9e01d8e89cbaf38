"""Graded exercises of the course notebooks: a function the student writes, a check that grades it.

An exercise cell of a notebook holds a stub (``# YOUR CODE HERE``, then ``raise NotImplementedError``)
and ends with :func:`grade`, which prints the points earned and, when the answer is wrong, what the
check found. Each check compares the student's function with the package's own implementation (or
with a library's) on hand-made and random inputs, so a check grades the student's work, not the
package. The reference answers are in :mod:`safediff_core.exercises.solutions`: read them after
trying. The tests grade every solution (full points) and every notebook's stub (none).
"""

from safediff_core.exercises.grader import EXERCISES, Exercise, GradeResult, grade

__all__ = ["EXERCISES", "Exercise", "GradeResult", "grade"]
