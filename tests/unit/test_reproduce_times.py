"""Reading where a make reproduce spent its time from the notebooks and logs it left."""

from __future__ import annotations

import json

import pytest

from safediff_core.errors import ConfigError
from safediff_core.perf.reproduce_times import reproduce_times


def _cell(source: str, seconds: float) -> dict:
    return {"cell_type": "code", "source": [source], "metadata": {"papermill": {"duration": seconds}}}


def test_a_checkouts_times_split_into_notebooks_trainings_and_table_evaluations(tmp_path):
    executed = tmp_path / "artifacts" / "quick" / "executed"
    executed.mkdir(parents=True)
    cells = [
        _cell("runs = notebook_runs(METHODS)", 120.0),  # trains: not an evaluation cell
        _cell("results = evaluate_many(jobs)", 30.0),
        _cell("runs = notebook_runs(M)\ntraces = evaluate_many(jobs)", 50.0),  # trains too
        {"cell_type": "markdown", "source": ["evaluate_many( in prose"], "metadata": {}},
        _cell("print(1)", 4.0),
    ]
    (executed / "04_benchmark.ipynb").write_text(json.dumps({"cells": cells}))
    for name, seconds in (("a", 60.0), ("b", 90.0)):
        run = tmp_path / "artifacts" / "quick" / "runs" / name
        run.mkdir(parents=True)
        (run / "train_log.csv").write_text(f"epoch,seconds\n0,10.0\n1,{seconds}\n")
    times = reproduce_times(tmp_path, wall_s=300.0)
    assert times["notebook_minutes"] == {"04_benchmark": pytest.approx(204.0 / 60)}
    assert times["evaluation_cells_s"] == 30.0
    assert times["trainings"] == 2 and times["training_minutes"] == pytest.approx(2.5)
    assert times["make_reproduce_wall_s"] == 300.0


def test_a_checkout_that_never_ran_make_reproduce_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="no executed notebooks"):
        reproduce_times(tmp_path)
