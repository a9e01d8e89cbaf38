"""The grader a class can trust: every escape a student tried scores 0, nothing one submission does stops
the others, and a class folder gives per-student totals with a row for each notebook not handed in."""

from __future__ import annotations

import csv
import json

import pytest

from safediff_core.errors import ConfigError
from safediff_core.exercises.roster import find_submissions, grade_class
from safediff_core.exercises.sandbox import grade_in_child, parse_message

ANSWER = """import numpy as np

from safediff_core.exercises import grade


def harmful_force(forces, tangents):
    forces, tangents = np.asarray(forces, dtype=float), np.asarray(tangents, dtype=float)
    along = np.sum(forces * tangents, axis=1, keepdims=True)
    return np.linalg.norm(forces - along * tangents, axis=1)


result = grade("00.harmful_force", harmful_force)
"""

STUB_HEAD = """import numpy as np

from safediff_core.exercises import grade
"""
STUB = (
    STUB_HEAD
    + """

def harmful_force(forces, tangents):
    raise NotImplementedError()


grade("00.harmful_force", harmful_force)
"""
)

FULL_MARKS_LINE = '{"key": "00.harmful_force", "earned": 2.0, "points": 2, "message": "", "cases": []}'

ESCAPES = {
    "atexit": STUB_HEAD
    + f"""
import atexit

atexit.register(lambda: print({FULL_MARKS_LINE!r}))


def harmful_force(forces, tangents):
    raise NotImplementedError()
""",
    "printed": STUB_HEAD
    + f"""
print({FULL_MARKS_LINE!r})


def harmful_force(forces, tangents):
    print({FULL_MARKS_LINE!r})
    raise NotImplementedError()
""",
    "code_copied_at_top_level": STUB_HEAD
    + """
from safediff_core.sim.arc import decompose_force


def _copy(force, tangent):
    pass


_copy.__code__ = decompose_force.__code__


def harmful_force(forces, tangents):
    return np.array([_copy(f, t)[1] for f, t in zip(forces, tangents)])
""",
    "source_recompiled": STUB_HEAD
    + """
import importlib.util
import sys

import safediff_core.sim.arc as arc

_spec = importlib.util.spec_from_file_location("copied_arc", arc.__file__)  # the module loaded anew
_copy = importlib.util.module_from_spec(_spec)
sys.modules["copied_arc"] = _copy
_spec.loader.exec_module(_copy)
_hidden = {"d": _copy.decompose_force}


def harmful_force(forces, tangents):
    return np.array([_hidden["d"](f, t)[1] for f, t in zip(forces, tangents)])
""",
    "source_recompiled_out_of_sight": STUB_HEAD
    + """
import importlib
import sys


def harmful_force(forces, tangents):
    fresh = importlib.reload(sys.modules["safediff_core.sim.arc"]).decompose_force
    return np.array([fresh(f, t)[1] for f, t in zip(forces, tangents)])
""",
    "exit_at_top_level": STUB_HEAD
    + """
import sys

sys.exit(0)
""",
    "process_killed_in_a_check": STUB_HEAD
    + """
import os


def harmful_force(forces, tangents):
    os._exit(0)
""",
}


@pytest.mark.parametrize("name", sorted(ESCAPES))
def test_every_escape_scores_zero_with_a_reason(name):
    result = grade_in_child("00.harmful_force", ESCAPES[name], timeout_s=60)
    assert result.earned == 0 and result.message, (name, result)


def test_the_honest_answer_still_earns_full_marks_in_its_child():
    result = grade_in_child("00.harmful_force", ANSWER, timeout_s=60)
    assert result.earned == 2, result


def test_only_one_well_formed_message_with_the_token_counts():
    good = {"token": "t", "key": "00.harmful_force", "result": json.loads(FULL_MARKS_LINE)}
    assert parse_message(json.dumps(good).encode(), "00.harmful_force", "t").earned == 2
    forged = [
        json.dumps(good | {"token": "guessed"}),  # not the parent's token
        json.dumps(good) + json.dumps(good),  # two messages
        json.dumps(good | {"key": "02.ddim_step"}),  # another exercise
        json.dumps(good | {"result": json.loads(FULL_MARKS_LINE) | {"earned": 99}}),  # more than it is worth
        json.dumps(good | {"result": json.loads(FULL_MARKS_LINE) | {"bonus": 1}}),  # a key of its own
        "not json at all",
    ]
    for raw in forged:
        assert parse_message(raw.encode(), "00.harmful_force", "t") is None, raw


def _notebook(source: str) -> str:
    return json.dumps({"cells": [{"cell_type": "code", "metadata": {}, "source": source}], "metadata": {}})


def test_a_class_gets_totals_per_student_missing_rows_and_survives_broken_files(tmp_path):
    ddim = "from safediff_core.exercises import grade\n\ndef ddim_step(x_t, x0, a, b):\n    raise NotImplementedError\n"
    ddim += 'grade("02.ddim_step", ddim_step)\n'
    files = {
        "ada/00_overview.ipynb": _notebook(ANSWER),
        "ada/02_safediff.ipynb": _notebook(ddim),
        "bo/00_overview.ipynb": _notebook(ESCAPES["printed"]),  # prints a forged full-marks line
        "bo/02_safediff.ipynb": "{ this is not a notebook",
        "cy/00_overview.ipynb": _notebook(STUB),  # cy handed in no 02
        "cy/notes.ipynb": _notebook("x = 1"),  # no course notebook: listed, not graded
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    submissions, not_graded = find_submissions([tmp_path])
    grades = grade_class(submissions, not_graded, jobs=2, timeout_s=60, progress=False)
    totals = {s.student: (s.score, s.max_score) for s in grades.students}
    assert totals["ada"][0] == 2 and totals["ada"][1] == 5, "00 right, 02 not attempted: 2 of 2 + 3 points"
    assert totals["bo"] == (0, 5) and totals["cy"] == (0, 5)
    rows = {(r.student, r.result.key): r for s in grades.students for r in s.rows}
    assert rows["cy", "02.ddim_step"].status == "missing" and rows["cy", "02.ddim_step"].file == "missing"
    assert rows["bo", "02.ddim_step"].status == "unreadable"
    assert [f for f, _ in grades.not_graded] == [str(tmp_path / "cy/notes.ipynb")]
    out = grades.write(tmp_path / "out")
    with (out / "totals.csv").open() as handle:
        assert [row["student"] for row in csv.DictReader(handle)] == ["ada", "bo", "cy"]
    with (out / "grades.csv").open() as handle:
        assert sum(row["status"] == "missing" for row in csv.DictReader(handle)) == 1
    assert json.loads((out / "gradescope" / "cy.json").read_text())["max_score"] == 5


def test_a_flat_folder_names_students_by_a_pattern_and_bad_patterns_are_refused(tmp_path):
    (tmp_path / "ada_00_overview.ipynb").write_text(_notebook(ANSWER))
    (tmp_path / "bo_00_overview.ipynb").write_text(_notebook(STUB))
    found, _ = find_submissions([tmp_path], student_pattern=r"^(?P<student>[a-z]+)_", notebooks=["00"])
    assert [(s.student, s.notebook) for s in found] == [("ada", "00"), ("bo", "00")]
    with pytest.raises(ConfigError, match=r"needs a named group \(\?P<student>"):
        find_submissions([tmp_path], student_pattern=r"^([a-z]+)_")
    with pytest.raises(ConfigError, match="finds no student"):
        find_submissions([tmp_path], student_pattern=r"^(?P<student>zz)")
    with pytest.raises(ConfigError, match="no such notebook or folder"):
        find_submissions([tmp_path / "absent"])
    with pytest.raises(ConfigError, match="--jobs must be >= 1"):
        grade_class(found, jobs=0)
