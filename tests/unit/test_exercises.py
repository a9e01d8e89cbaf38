"""The graded exercises: every instructor answer earns full points, every student stub none, a partly
right answer the points of the checks it passes, a stub that calls the package's own reference
nothing (whatever alias it uses); the student notebooks are what the instructor's generate."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from safediff_core.errors import ConfigError
from safediff_core.exercises import EXERCISES, grade
from safediff_core.exercises.roster import grade_submission
from safediff_core.exercises.student_version import stale_student_notebooks
from safediff_core.exercises.submissions import exercise_cells, grade_cell
from safediff_core.utils.notebook_runner import notebook_paths


def _cells(instructor: bool) -> dict[str, tuple[str, str]]:
    """Exercise key -> (notebook stem, the source of the code cell that grades it)."""
    found: dict[str, tuple[str, str]] = {}
    for path in notebook_paths(instructor=instructor):
        for key, source in exercise_cells(json.loads(path.read_text())).items():
            assert key not in found, f"{key} is graded twice"
            found[key] = (path.stem, source)
    return found


STUDENT, INSTRUCTOR = _cells(False), _cells(True)


def test_the_student_notebooks_are_what_the_instructors_generate():
    assert stale_student_notebooks() == [], "run: python -m safediff_core student-notebooks"


def test_each_exercise_is_graded_once_in_its_own_notebook():
    for cells in (STUDENT, INSTRUCTOR):
        assert set(cells) == set(EXERCISES)
        for key, (notebook, _) in cells.items():
            assert EXERCISES[key].notebook == notebook and key.startswith(notebook[:2] + ".")


@pytest.mark.parametrize("key", list(EXERCISES))
def test_the_instructors_answer_alone_earns_every_point_check_by_check(key):
    """Run as the grader runs it: the cell alone (its own imports), without its grade call."""
    result = grade_cell(key, INSTRUCTOR[key][1])
    assert result.earned == result.points > 0, result
    assert len(result.cases) >= 2 and all(c.earned == c.points > 0 for c in result.cases)
    assert sum(c.points for c in result.cases) == pytest.approx(result.points), "the checks share the points"
    assert "### BEGIN SOLUTION" not in STUDENT[key][1] and "# YOUR CODE HERE" in STUDENT[key][1]


@pytest.mark.parametrize("key", list(EXERCISES))
def test_the_students_stub_earns_nothing_and_says_it_is_not_attempted(key, capsys):
    namespace: dict = {}
    exec(STUDENT[key][1], namespace)  # the cell as a student first runs it
    assert namespace["result"].earned == 0 and "Not attempted" in namespace["result"].message
    assert f"{key}: not yet, 0/" in capsys.readouterr().out


def test_a_partly_right_answer_earns_the_checks_it_passes_and_is_told_which_fail():
    def whole_force(forces, tangents):  # right only where the force is across the tangent
        return np.linalg.norm(forces, axis=1)

    result = grade("00.harmful_force", whole_force, verbose=False)
    assert result.earned == 0.5 and result.message == "1 of 4 checks pass."
    assert "along the tangent" in str(result) and "across" not in str(result)

    def normal_interval(values, resamples, rng):
        half = 1.96 * values.std(ddof=1) / np.sqrt(len(values))
        return values.mean() - half, values.mean() + half

    result = grade("04.bootstrap_interval", normal_interval, verbose=False)
    assert result.earned == 2.5 and "normal approximation" in str(result)

    def crashes(*args):
        raise KeyError("oops")

    result = grade("07.dagger_aggregate", crashes, verbose=False)
    assert result.earned == 0 and "raised KeyError" in str(result)


def test_calling_the_packages_own_reference_earns_nothing_through_any_alias():
    from diffusers import DDIMScheduler

    import safediff_core.sim.arc as arc_module
    from safediff_core.sim.arc import decompose_force as kept_alias

    looked_up = arc_module.decompose_force

    def via_alias(forces, tangents):
        return np.array([kept_alias(f, t)[1] for f, t in zip(forces, tangents, strict=True)])

    def via_module(forces, tangents):
        reference = getattr(arc_module, "decompose_force")  # noqa: B009 - looked up by name while grading
        return np.array([reference(f, t)[1] for f, t in zip(forces, tangents, strict=True)])

    def swallowing(forces, tangents):  # catches the refusal and returns the reference's answer anyway
        try:
            return via_alias(forces, tangents)
        except Exception:  # noqa: BLE001
            return np.linalg.norm(forces, axis=1)

    for cheat in (via_alias, via_module, swallowing):
        result = grade("00.harmful_force", cheat, verbose=False)
        assert result.earned == 0 and "package's own decompose_force" in result.message, (cheat.__name__, result)
    assert looked_up(np.array([0.0, 4.0, 0.0]), np.array([1.0, 0.0, 0.0]))[1] == 4.0, "restored after grading"

    scheduler = DDIMScheduler(num_train_timesteps=100, clip_sample=False, prediction_type="sample")
    scheduler.set_timesteps(10)
    bound_step = scheduler.step  # a bound method kept from before grading

    def ddim_via_diffusers(x_t, x0_pred, alpha_bar_t, alpha_bar_prev):
        return bound_step(x0_pred, scheduler.timesteps[0], x_t).prev_sample

    result = grade("02.ddim_step", ddim_via_diffusers, verbose=False)
    assert result.earned == 0 and "DDIMScheduler.step" in result.message


def test_grade_on_a_class_folder_gives_zero_full_and_partial_marks_and_a_gradescope_report(tmp_path):
    instructor = next(p for p in notebook_paths(instructor=True) if p.name.startswith("00_"))
    student = next(p for p in notebook_paths() if p.name.startswith("00_"))
    partial = json.loads(student.read_text())
    for cell in partial["cells"]:
        if "# YOUR CODE HERE" in "".join(cell["source"]):
            source = "".join(cell["source"]).replace(
                "    # YOUR CODE HERE\n    raise NotImplementedError()", "    return 0 * forces[:, 0]"
            )
            cell["source"] = source.splitlines(keepends=True)
    for name, text in (
        ("stub", student.read_text()),
        ("answer", instructor.read_text()),
        ("partial", json.dumps(partial)),
    ):
        (tmp_path / name).mkdir()
        (tmp_path / name / student.name).write_text(text)
    out = tmp_path / "grades"
    done = subprocess.run(
        [sys.executable, "-m", "safediff_core", "grade", str(tmp_path), "--jobs", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    report = {row["student"]: row for row in json.loads((out / "report.json").read_text())["students"]}
    assert {name: row["score"] for name, row in report.items()} == {"stub": 0, "answer": 2, "partial": 0.5}
    assert all(row["max_score"] == 2 and len(row["tests"]) == 4 for row in report.values())
    assert sum(t["score"] for t in report["partial"]["tests"]) == 0.5, "one check passes: the force along the arc"
    assert "Not attempted" in report["stub"]["tests"][0]["output"]
    assert json.loads((out / "gradescope" / "partial.json").read_text()) == report["partial"]
    assert "partial" in done.stdout and "0.5" in done.stdout


def test_a_missing_cell_an_endless_loop_and_a_cell_that_does_not_parse_score_zero(tmp_path):
    def notebook(source: str) -> dict:
        return {"cells": [{"cell_type": "code", "metadata": {}, "source": source}], "metadata": {}}

    cases = {
        "00_missing.ipynb": (notebook("print('no exercise here')"), "missing"),
        "00_loop.ipynb": (
            notebook(
                'def harmful_force(f, t):\n    while True:\n        pass\ngrade("00.harmful_force", harmful_force)'
            ),
            "ran past",
        ),
        "00_syntax.ipynb": (
            notebook('def harmful_force(f, t)\n    return f\ngrade("00.harmful_force", harmful_force)'),
            "does not parse",
        ),
    }
    for name, (content, expected) in cases.items():
        (tmp_path / name).write_text(json.dumps(content))
        result = grade_submission(tmp_path / name, timeout_s=5)[0]
        assert result.earned == 0 and expected in result.message, (name, result)
    (tmp_path / "essay.ipynb").write_text(json.dumps(notebook("x = 1")))
    with pytest.raises(ConfigError, match="no exercise cell"):
        grade_submission(tmp_path / "essay.ipynb")


def test_an_unknown_exercise_is_refused_with_the_valid_keys():
    with pytest.raises(ConfigError, match="00.harmful_force"):
        grade("99.nothing", lambda: None)


def test_a_graded_function_is_put_to_work_only_once_it_is_written():
    from safediff_core.exercises.answers import written

    def stub(x):
        raise NotImplementedError()

    assert not written(stub, 1.0)
    assert written(lambda x: 2 * x, 1.0)
    with pytest.raises(ZeroDivisionError):  # a written function's own error is the student's to see
        written(lambda x: x / 0, 1.0)
