"""The graded exercises: every reference answer earns full points, every notebook's stub earns none,
a wrong answer is told what is wrong, and each exercise sits in its own notebook."""

from __future__ import annotations

import json

import numpy as np
import pytest

from safediff_core.errors import ConfigError
from safediff_core.exercises import EXERCISES, grade, solutions
from safediff_core.utils.notebook_runner import notebook_paths


def _exercise_cells() -> dict[str, tuple[str, str]]:
    """Exercise key -> (notebook stem, the source of the code cell that grades it)."""
    found: dict[str, tuple[str, str]] = {}
    for path in notebook_paths():
        for cell in json.loads(path.read_text())["cells"]:
            source = "".join(cell["source"])
            if cell["cell_type"] == "code" and "grade(" in source:
                key = source.split('grade("', 1)[1].split('"', 1)[0]
                assert key not in found, f"{key} is graded twice"
                found[key] = (path.stem, source)
    return found


CELLS = _exercise_cells()


def test_each_exercise_is_graded_once_in_its_own_notebook():
    assert set(CELLS) == set(EXERCISES)
    for key, (notebook, _) in CELLS.items():
        assert EXERCISES[key].notebook == notebook and key.startswith(notebook[:2] + ".")


@pytest.mark.parametrize("key", list(EXERCISES))
def test_the_reference_answer_earns_every_point(key):
    result = grade(key, getattr(solutions, key.split(".", 1)[1]), verbose=False)
    assert result.earned == result.points > 0, result


@pytest.mark.parametrize("key", list(EXERCISES))
def test_the_notebooks_stub_earns_nothing_and_says_it_is_not_attempted(key, capsys):
    namespace: dict = {}
    exec(CELLS[key][1], namespace)  # the cell as a student first runs it
    assert "# YOUR CODE HERE" in CELLS[key][1]
    assert namespace["result"].earned == 0 and "Not attempted" in namespace["result"].message
    assert f"{key}: not yet, 0/" in capsys.readouterr().out


def test_a_wrong_answer_earns_nothing_and_is_told_why():
    def whole_force(forces, tangents):
        return np.linalg.norm(forces, axis=1)

    result = grade("00.harmful_force", whole_force, verbose=False)
    assert result.earned == 0 and "along the tangent" in result.message

    def normal_interval(values, resamples, rng):
        half = 1.96 * values.std(ddof=1) / np.sqrt(len(values))
        return values.mean() - half, values.mean() + half

    result = grade("04.bootstrap_interval", normal_interval, verbose=False)
    assert result.earned == 0 and "normal approximation" in result.message

    def crashes(*args):
        raise KeyError("oops")

    assert "raised KeyError" in grade("07.dagger_aggregate", crashes, verbose=False).message


def test_an_unknown_exercise_is_refused_with_the_valid_keys():
    with pytest.raises(ConfigError, match="00.harmful_force"):
        grade("99.nothing", lambda: None)
