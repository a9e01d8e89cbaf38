"""The open exercises' checks: a function the student writes for the exercise, and a check that asserts
on what *their* function returns.

A check cell that re-ran the exercise itself would pass whatever the student did. Here the exercise is
a function in the student's notebook (nbgrader's stub in their copy, the instructor's answer key in
``instructor/``), and :func:`check_answer` calls it and hands its result to the notebook's check. A
function left as the stub is "not answered yet", so a notebook run end to end (papermill, the tests)
passes by it; an answer the check refuses raises, with the check's reason.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def check_answer(exercise: str, answer: Callable[[], T], check: Callable[[T], str]) -> T | None:
    """Call the student's ``answer`` for ``exercise`` and run ``check`` on its result, which asserts on it
    and returns what it found (printed); ``None`` when the answer is still the stub."""
    try:
        value = answer()
    except NotImplementedError:
        print(f"{exercise}: not answered yet. Write the function above, then run this cell again.")
        return None
    print(f"{exercise}: {check(value)}")
    return value


def written(function: Callable, *probe) -> bool:
    """Whether the student's ``function`` is written: it runs on ``probe`` without the stub's
    ``NotImplementedError``. A cell that puts a graded function to work (the notebook driven by the
    student's own code) runs it only then, and says so otherwise."""
    try:
        function(*probe)
    except NotImplementedError:
        return False
    return True
