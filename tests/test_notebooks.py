"""Every course notebook executes end to end with papermill at the ``smoke`` profile, in order.

Figures go to a temporary directory, so a test run never overwrites the committed ``figures/``.
"""

from __future__ import annotations

import pytest

from safediff_core.notebook_runner import notebook_paths, run_notebook

NOTEBOOKS = notebook_paths()


def test_notebooks_exist():
    assert [p.name[:2] for p in NOTEBOOKS] == sorted(p.name[:2] for p in NOTEBOOKS)
    assert NOTEBOOKS and NOTEBOOKS[0].name == "00_overview.ipynb"


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_at_smoke(path, tmp_path_factory):
    base = tmp_path_factory.mktemp(path.stem)
    executed = run_notebook(
        path,
        profile="smoke",
        seed=0,
        figures_dir=base / "figures",
        artifacts_dir=base / "artifacts",
        executed_dir=base / "executed",
        progress=False,
    )
    assert executed.exists()
    produced = sorted(f.name for f in (base / "figures").iterdir())
    assert produced, "a notebook should save at least one figure or table"
    for name in produced:
        if name.endswith((".png", ".html", ".csv")):
            assert name.rsplit(".", 1)[0] + ".json" in produced, f"{name} lacks its provenance JSON"
